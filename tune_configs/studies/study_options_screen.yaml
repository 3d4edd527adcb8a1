# Options study (benchmarks/results/options_study.md) screen: a termination objective that aims at a duration (a learned margin xi per option, the dual
# of a target termination rate 1/duration) against today's fixed xi 0.002, SOC and OC with the same change,
# DoorKey-5x5, screen seeds 100-102 (never used to report a confirmation). Rows fixed before any run.
name: study_options_screen
description: SOC and OC on MiniGrid-DoorKey-5x5, fixed xi 0.002 against learned xi for 4- and 8-step options, 3 screen seeds, 100k env steps.
algorithms:
  - {name: SOC, label: "SOC xi 0.002"}
  - {name: SOC, label: "SOC duration 4", training: {target_option_duration: 4}}
  - {name: SOC, label: "SOC duration 8", training: {target_option_duration: 8}}
  - {name: OC, label: "OC xi 0.002"}
  - {name: OC, label: "OC duration 4", training: {target_option_duration: 4}}
  - {name: OC, label: "OC duration 8", training: {target_option_duration: 8}}
environments:
  - {name: MiniGrid-DoorKey-5x5-v0, label: DoorKey-5x5, preset: minigrid-doorkey}
seeds: [100, 101, 102]
budget_env_steps: 100000
evaluation: {interval_env_steps: 10000, episodes: 20, explore: true}
resources: {num_env_runners: 0, max_concurrent_trials: 2}
checkpoint: {every_evaluations: 5, num_to_keep: 1}
