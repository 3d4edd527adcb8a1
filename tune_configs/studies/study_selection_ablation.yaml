# state_abstraction.md section 3: the causal ablation of SOC's state abstraction, and the lever that lets its
# selection move. Rows against SOC with the minigrid-doorkey preset: W^P frozen at its random draw
# (selection_lr 0: is training the selection worth anything?), every option reading every mechanism (top_k 4:
# is the mask worth anything?), the sampled selection with W^P at 20x the actor's rate (selection_lr 0.01:
# section 2's lever with the bound it lacked), and OC (no mechanisms at all). Rule fixed before any run, in
# section 3.
name: study_selection_ablation
description: SOC, SOC with W^P frozen, SOC with top_k 4, SOC sampled with selection_lr 0.01, and OC on MiniGrid-DoorKey-5x5, preset minigrid-doorkey, seeds 100-103, 100k env steps.
algorithms:
  - SOC
  - {name: SOC, label: "SOC frozen selection", training: {selection_lr: 0.0}}
  - {name: SOC, label: "SOC top_k 4", training: {top_k: 4}}
  - {name: SOC, label: "SOC sampled selection_lr 0.01", training: {mechanism_selection: sampled, selection_lr: 0.01}}
  - OC
environments:
  - {name: MiniGrid-DoorKey-5x5-v0, label: DoorKey-5x5, preset: minigrid-doorkey}
seeds: [100, 101, 102, 103]
budget_env_steps: 100000
evaluation: {interval_env_steps: 10000, episodes: 20, explore: true}
resources: {num_env_runners: 0, max_concurrent_trials: 2}
checkpoint: {every_evaluations: 5, num_to_keep: 1}
