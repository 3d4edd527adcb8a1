# Thesis Fig. 5-8: SOC vs OC on sparse-reward Reacher, where state abstraction should not help.
# Tolerance 0.03 (the package default, as the authors' code); 0.003 is the thesis text's setting.
name: reacher
description: SOC vs OC on SparseReacher-v0 (continuous actions), 10 seeds.
algorithms: [SOC, OC]
environments:
  - name: SparseReacher-v0
    preset: reacher
seeds: 10
budget_env_steps: 500000
evaluation:
  interval_env_steps: 10000
  episodes: 20
checkpoint:
  every_evaluations: 5
