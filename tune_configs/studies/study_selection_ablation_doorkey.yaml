# state_abstraction.md section 4: section 3's ablation confirmed on DoorKey-6x6 with the reproduction's protocol.
# Rows SOC with W^P frozen at its random draw (selection_lr 0) and SOC with every option reading every mechanism
# (top_k 4), seeds 0-2, 500k env steps; they are measured against the reproduction's SOC and OC rows of the same
# preset, seeds and protocol (reproduction_doorkey.yaml, run at 620c0ed), which start from the same weights on each
# seed. Rule fixed before any run, in section 4.
name: study_selection_ablation_doorkey
description: SOC with W^P frozen and SOC with top_k 4 on MiniGrid-DoorKey-6x6, preset minigrid-doorkey, seeds 0-2, 500k env steps, the reproduction's protocol.
algorithms:
  - {name: SOC, label: "SOC frozen selection", training: {selection_lr: 0.0}}
  - {name: SOC, label: "SOC top_k 4", training: {top_k: 4}}
environments:
  - {name: MiniGrid-DoorKey-6x6-v0, label: DoorKey-6x6, preset: minigrid-doorkey}
seeds: [0, 1, 2]
budget_env_steps: 500000
evaluation: {interval_env_steps: 25000, episodes: 20, explore: true}
resources: {num_env_runners: 0, max_concurrent_trials: 2}
checkpoint: {every_evaluations: 4, num_to_keep: 1}
