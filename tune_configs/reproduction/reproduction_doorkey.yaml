# Reproduction (benchmarks/results/reproduction/), thesis Table 5.6 (DoorKey column) at reduced scale: SOC against OC, A2C, A2C-RIM and a tuned
# PPO-LSTM, every algorithm with the library's defaults, 3 seeds. The MiniGrid table is three files, one per
# domain (an experiment has one budget): reproduction_empty.yaml (150k), reproduction_multiroom.yaml (300k),
# this file (500k); benchmarks/reproduction.py puts them beside the thesis's table.
# Protocol of every reproduction file: 20 evaluations per run (every budget/20 env steps), 20 episodes each,
# actions, options and terminations sampled as in training.
name: reproduction_doorkey
description: SOC, OC, A2C, A2C-RIM and PPO-LSTM (rl-starter-files settings) on DoorKey-6x6, 3 seeds, 500k env steps.
algorithms: [SOC, OC, A2C, A2C-RIM, {name: PPO-MiniGrid, label: PPO-LSTM}]
environments:
  - {name: MiniGrid-DoorKey-6x6-v0, label: DoorKey-6x6, preset: minigrid-doorkey}
seeds: [0, 1, 2]
budget_env_steps: 500000
evaluation: {interval_env_steps: 25000, episodes: 20, explore: true}
resources: {num_env_runners: 0, max_concurrent_trials: 2}
checkpoint: {every_evaluations: 4, num_to_keep: 1}
