# Issue 12 screen: what keeps SOC's options alive for more than a step (DoorKey-5x5, library defaults otherwise).
# The library default (xi 0.002, absolute) and xi 0.01 are rows 5 and 6 of study_doorkey_screen.yaml.
name: study_termination_screen
description: SOC on MiniGrid-DoorKey-5x5 with three termination margins, 3 seeds, 100k env steps.
algorithms:
  - {name: SOC, label: "xi 0.005", training: {termination_margin: 0.005}}
  - name: SOC
    label: "normalized A, xi 0.25 std"
    training: {normalize_termination_advantage: true, termination_margin: 0.25}
  - name: SOC
    label: "normalized A, xi 1 std"
    training: {normalize_termination_advantage: true, termination_margin: 1.0}
environments:
  - {name: MiniGrid-DoorKey-5x5-v0, label: DoorKey-5x5, preset: minigrid-doorkey}
seeds: [0, 1, 2]
budget_env_steps: 100000
evaluation: {interval_env_steps: 10000, episodes: 10}
resources: {num_env_runners: 0, max_concurrent_trials: 2}
checkpoint: {every_evaluations: 2, num_to_keep: 1}
