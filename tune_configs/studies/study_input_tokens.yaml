# state_abstraction.md section 6: mechanisms that attend to parts of the observation. mechanism_inputs: tokens
# (not in the thesis) reads MiniGrid's 7x7 view as 49 cell tokens and gives each mechanism its own attention over
# them and a null token, so an option sees only the cells its active mechanisms attend to. Rows: tokens at the
# preset's top_k 3 and its mask ablation (top_k 4: every option reads every mechanism), on section 3's seeds,
# budget and evaluation; section 3's SOC, SOC top_k 4 and OC rows and section 5's split rows are the others.
# Rule fixed before any run, in section 6.
name: study_input_tokens
description: SOC with token inputs at top_k 3 and 4 on MiniGrid-DoorKey-5x5, preset minigrid-doorkey, seeds 100-103, 100k env steps.
algorithms:
  - {name: SOC, label: "SOC tokens", training: {mechanism_inputs: tokens}}
  - {name: SOC, label: "SOC tokens top_k 4", training: {mechanism_inputs: tokens, top_k: 4}}
environments:
  - {name: MiniGrid-DoorKey-5x5-v0, label: DoorKey-5x5, preset: minigrid-doorkey}
seeds: [100, 101, 102, 103]
budget_env_steps: 100000
evaluation: {interval_env_steps: 10000, episodes: 20, explore: true}
resources: {num_env_runners: 0, max_concurrent_trials: 2}
checkpoint: {every_evaluations: 5, num_to_keep: 1}
