# Reproduction (benchmarks/results/reproduction/), thesis Figs 5-6 and 5-7 at reduced scale: SOC vs OC on Moving Bandits with 2, 5 and 25 goals
# (one true goal), the library's defaults, 3 seeds; the report plots normalised AUC against the goals.
# Protocol of every reproduction file: 20 evaluations per run, 20 sampled episodes each.
name: reproduction_moving_bandits
description: SOC vs OC on MovingBandits-v0 with 2, 5 and 25 goals, 3 seeds, 200k env steps.
algorithms: [SOC, OC]
environments:
  - {name: MovingBandits-v0, preset: moving-bandits, env_config: {num_goals: 2}}
  - {name: MovingBandits-v0, preset: moving-bandits, env_config: {num_goals: 5}}
  - {name: MovingBandits-v0, preset: moving-bandits, env_config: {num_goals: 25}}
seeds: [0, 1, 2]
budget_env_steps: 200000
evaluation: {interval_env_steps: 10000, episodes: 20, explore: true}
resources: {num_env_runners: 0, max_concurrent_trials: 2}
checkpoint: {every_evaluations: 4, num_to_keep: 1}
report: {auc_versus: num_goals}
