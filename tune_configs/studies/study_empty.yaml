# DoorKey study (benchmarks/results/doorkey_study.md) check: SOC with the library's defaults still learns Empty-Random-6x6 (thesis Table 5.6: V 0.92 +- 0.12).
name: study_empty
description: SOC on MiniGrid-Empty-Random-6x6, library defaults, 3 seeds, 150k env steps.
algorithms: [SOC]
environments:
  - {name: MiniGrid-Empty-Random-6x6-v0, label: Empty-Random-6x6, preset: minigrid-empty}
seeds: [0, 1, 2]
budget_env_steps: 150000
evaluation: {interval_env_steps: 10000, episodes: 20}
resources: {num_env_runners: 0, max_concurrent_trials: 2}
checkpoint: {every_evaluations: 5, num_to_keep: 1}
