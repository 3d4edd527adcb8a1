# DoorKey study (benchmarks/results/doorkey_study.md) screen: what keeps SOC's options alive for more than a step, and a lower target entropy
# (DoorKey-5x5, library defaults otherwise). The library default (xi 0.002, absolute, target entropy
# "auto" = 0.5 log 7 = 0.97 nats) and xi 0.01 are rows 5 and 6 of study_doorkey_screen.yaml.
name: study_termination_screen
description: SOC on MiniGrid-DoorKey-5x5 with three termination margins and a lower target entropy, 3 seeds, 100k.
algorithms:
  - {name: SOC, label: "xi 0.005", training: {termination_margin: 0.005}}
  - name: SOC
    label: "normalized A, xi 0.25 std"
    training: {normalize_termination_advantage: true, termination_margin: 0.25}
  - name: SOC
    label: "normalized A, xi 1 std"
    training: {normalize_termination_advantage: true, termination_margin: 1.0}
  - {name: SOC, label: "target entropy 0.39 (0.2 log 7)", training: {target_entropy: 0.39}}
environments:
  - {name: MiniGrid-DoorKey-5x5-v0, label: DoorKey-5x5, preset: minigrid-doorkey}
seeds: [0, 1, 2]
budget_env_steps: 100000
evaluation: {interval_env_steps: 10000, episodes: 10}
resources: {num_env_runners: 0, max_concurrent_trials: 2}
checkpoint: {every_evaluations: 2, num_to_keep: 1}
