# DoorKey study (benchmarks/results/doorkey_study.md) screen: which departures from the thesis make SOC learn DoorKey (cheap version, DoorKey-5x5).
# Each row adds one change (or a named pair) to the row above; all rows start from the thesis's values
# (preset minigrid-doorkey-thesis), so row 5 is the library's default and row 6 differs from it in xi only.
name: study_doorkey_screen
description: SOC on MiniGrid-DoorKey-5x5, thesis preset plus cumulative changes, 3 seeds, 100k env steps.
algorithms:
  - {name: SOC, label: "1 thesis"}
  - {name: SOC, label: "2 +returns", training: {gamma: 0.99, td_lambda: 0.9}}
  - {name: SOC, label: "3 +tau+alpha", training: {gamma: 0.99, td_lambda: 0.9, tau: 0.05, target_entropy: auto}}
  - name: SOC
    label: "4 +V policy"
    training: {gamma: 0.99, td_lambda: 0.9, tau: 0.05, target_entropy: auto, option_value: policy}
  - name: SOC
    label: "5 +xi 0.002"
    training: {gamma: 0.99, td_lambda: 0.9, tau: 0.05, target_entropy: auto, option_value: policy, termination_margin: 0.002}
  - name: SOC
    label: "6 +xi 0.01"
    training: {gamma: 0.99, td_lambda: 0.9, tau: 0.05, target_entropy: auto, option_value: policy, termination_margin: 0.01}
environments:
  - {name: MiniGrid-DoorKey-5x5-v0, label: DoorKey-5x5, preset: minigrid-doorkey-thesis}
seeds: [0, 1, 2]
budget_env_steps: 100000
evaluation: {interval_env_steps: 10000, episodes: 10}
# One CPU per trial (sampling in the trial's process), two trials at a time on two cores.
resources: {num_env_runners: 0, max_concurrent_trials: 2}
checkpoint: {every_evaluations: 2, num_to_keep: 1}
