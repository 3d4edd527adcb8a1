# Options study (benchmarks/results/options_study.md) confirmation: the screen's learned-margin row taken by the rule of benchmarks/results/options_study.md
# (no SOC row met the option bar on DoorKey-5x5; duration 4 had the higher mean V) beside today's defaults,
# DoorKey-6x6, seeds 0-4, 500k env steps, the evaluation protocol of time_to_solve.md (20 episodes every 10k,
# sampled as in training). Rows fixed before any run.
name: study_options_doorkey
description: SOC on MiniGrid-DoorKey-6x6, today's fixed xi 0.002 against a learned xi for 4-step options, seeds 0-4, 500k env steps.
algorithms:
  - {name: SOC, label: "SOC xi 0.002"}
  - {name: SOC, label: "SOC duration 4", training: {target_option_duration: 4}}
environments:
  - {name: MiniGrid-DoorKey-6x6-v0, label: DoorKey-6x6, preset: minigrid-doorkey}
seeds: [0, 1, 2, 3, 4]
budget_env_steps: 500000
evaluation: {interval_env_steps: 10000, episodes: 20, explore: true}
resources: {num_env_runners: 0, max_concurrent_trials: 2}
checkpoint: {every_evaluations: 5, num_to_keep: 1}
