# state_abstraction.md section 2: under the thesis's fixed top-k, training never changed which mechanisms an SOC
# option reads (section 1: 0 of 81 options in 27 runs). Does drawing the k mechanisms at every step from
# softmax(W^P) (mechanism_selection: sampled) let the selection learn, and at what cost to learning? Rows: SOC
# with the minigrid-doorkey preset, the same with sampled selection (the one change), and OC (no abstraction).
# Rule fixed before any run, in section 2.
name: study_mechanism_selection
description: SOC (fixed top-k), SOC with sampled mechanism selection and OC on MiniGrid-DoorKey-5x5, preset minigrid-doorkey, seeds 100-103, 100k env steps.
algorithms:
  - SOC
  - {name: SOC, label: "SOC sampled selection", training: {mechanism_selection: sampled}}
  - OC
environments:
  - {name: MiniGrid-DoorKey-5x5-v0, label: DoorKey-5x5, preset: minigrid-doorkey}
seeds: [100, 101, 102, 103]
budget_env_steps: 100000
evaluation: {interval_env_steps: 10000, episodes: 20, explore: true}
resources: {num_env_runners: 0, max_concurrent_trials: 2}
checkpoint: {every_evaluations: 5, num_to_keep: 1}
