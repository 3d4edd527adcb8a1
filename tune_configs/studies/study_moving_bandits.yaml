# DoorKey study (benchmarks/results/doorkey_study.md) check: SOC and OC with the library's defaults on Moving Bandits with 2 and 5 goals (thesis Figs 5-6, 5-7).
name: study_moving_bandits
description: SOC and OC on MovingBandits-v0 with 2 and 5 goals, library defaults, 3 seeds, 200k env steps.
algorithms: [SOC, OC]
environments:
  - {name: MovingBandits-v0, preset: moving-bandits, env_config: {num_goals: 2}}
  - {name: MovingBandits-v0, preset: moving-bandits, env_config: {num_goals: 5}}
seeds: [0, 1, 2]
budget_env_steps: 200000
evaluation: {interval_env_steps: 10000, episodes: 20}
resources: {num_env_runners: 0, max_concurrent_trials: 2}
checkpoint: {every_evaluations: 4, num_to_keep: 1}
report: {auc_versus: num_goals}
