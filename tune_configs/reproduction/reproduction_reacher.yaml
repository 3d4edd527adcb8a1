# Reproduction (benchmarks/results/reproduction/), thesis Fig. 5-8 at reduced scale: SOC vs OC on sparse-reward Reacher (continuous actions), where
# state abstraction should not help; the library's defaults (tolerance 0.03), 3 seeds, reacher.yaml's budget.
# Protocol of every reproduction file: 20 evaluations per run, 20 sampled episodes each.
name: reproduction_reacher
description: SOC vs OC on SparseReacher-v0, 3 seeds, 500k env steps.
algorithms: [SOC, OC]
environments:
  - {name: SparseReacher-v0, label: SparseReacher, preset: reacher}
seeds: [0, 1, 2]
budget_env_steps: 500000
evaluation: {interval_env_steps: 25000, episodes: 20, explore: true}
resources: {num_env_runners: 0, max_concurrent_trials: 2}
checkpoint: {every_evaluations: 4, num_to_keep: 1}
