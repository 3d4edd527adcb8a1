# state_abstraction.md section 5: does SOC's mask matter once it removes information? mechanism_inputs: split
# (not in the thesis) gives mechanism k only its k-th slice of W^V x, so an option and its beta see only the
# slices of the mechanisms it reads; with the thesis's whole input every active mechanism reads all of W^V x and
# the mask picks cells, not information (section 3's reading of why the abstraction is inert). Rows: split at
# the preset's top_k 3 (one change from section 3's SOC row), split with top_k 2 (each option reads half of the
# features) and split with top_k 4 (no mask: every option reads every slice), on section 3's seeds, budget and
# evaluation, so that each seed's run starts from the weights of section 3's SOC run of that seed. Rule fixed
# before any run, in section 5.
name: study_split_inputs
description: SOC with split mechanism inputs at top_k 3, 2 and 4 on MiniGrid-DoorKey-5x5, preset minigrid-doorkey, seeds 100-103, 100k env steps.
algorithms:
  - {name: SOC, label: "SOC split", training: {mechanism_inputs: split}}
  - {name: SOC, label: "SOC split top_k 2", training: {mechanism_inputs: split, top_k: 2}}
  - {name: SOC, label: "SOC split top_k 4", training: {mechanism_inputs: split, top_k: 4}}
environments:
  - {name: MiniGrid-DoorKey-5x5-v0, label: DoorKey-5x5, preset: minigrid-doorkey}
seeds: [100, 101, 102, 103]
budget_env_steps: 100000
evaluation: {interval_env_steps: 10000, episodes: 20, explore: true}
resources: {num_env_runners: 0, max_concurrent_trials: 2}
checkpoint: {every_evaluations: 5, num_to_keep: 1}
