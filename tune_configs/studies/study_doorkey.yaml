# DoorKey study (benchmarks/results/doorkey_study.md) confirmation: SOC with the library's defaults (preset minigrid-doorkey) on DoorKey-6x6.
# The thesis (Table 5.6, 10 seeds): SOC V 0.87 +- 0.17. OC's rows: study_doorkey_oc.yaml.
name: study_doorkey
description: SOC on MiniGrid-DoorKey-6x6, library defaults, 3 seeds, 500k env steps.
algorithms: [SOC]
environments:
  - {name: MiniGrid-DoorKey-6x6-v0, label: DoorKey-6x6, preset: minigrid-doorkey}
seeds: [0, 1, 2]
budget_env_steps: 500000
evaluation: {interval_env_steps: 25000, episodes: 20}
resources: {num_env_runners: 0, max_concurrent_trials: 2}
checkpoint: {every_evaluations: 2, num_to_keep: 1}
