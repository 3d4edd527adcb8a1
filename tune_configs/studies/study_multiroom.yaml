# DoorKey study (benchmarks/results/doorkey_study.md) check: SOC with the library's defaults on MultiRoom-N2-S4 (thesis Table 5.6: V 0.75 +- 0.06).
name: study_multiroom
description: SOC on MiniGrid-MultiRoom-N2-S4, library defaults, 3 seeds, 300k env steps.
algorithms: [SOC]
environments:
  - {name: MiniGrid-MultiRoom-N2-S4-v0, label: MultiRoom-N2-S4, preset: minigrid-multiroom}
seeds: [0, 1, 2]
budget_env_steps: 300000
evaluation: {interval_env_steps: 15000, episodes: 20}
resources: {num_env_runners: 0, max_concurrent_trials: 2}
checkpoint: {every_evaluations: 4, num_to_keep: 1}
