# Two-core smoke experiment (`make smoke`): SOC and OC, two seeds, a small MiniGrid budget.
# Finishes in a few minutes on a laptop; the report lands in results/<name>/report.md.
name: smoke
description: SOC vs OC on MiniGrid-Empty-5x5 for a few thousand env steps, two seeds.
algorithms: [SOC, OC]
environments:
  - name: MiniGrid-Empty-5x5-v0
seeds: [0, 1]
budget_env_steps: 8000
evaluation:
  interval_env_steps: 1000
  episodes: 10
# The CI learning test's settings: smaller batches and a larger learning rate learn
# this small room in a few thousand steps.
training:
  lr: 0.001
  train_batch_size_per_learner: 320
# One CPU per trial (the EnvRunner samples in the trial's process), two trials at a time.
resources:
  num_env_runners: 0
