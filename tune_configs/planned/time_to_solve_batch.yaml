# soc_speed.md, "Fewer, larger updates": the confirmation of 128 sequences per update, which kept learning in the
# DoorKey-5x5 screen (studies/study_update_batch.yaml). Rows for benchmarks/time_to_solve.py (--rows-from): SOC with
# the minigrid-doorkey preset (64 sequences per update), the same with 128 at the same replay ratio, and PPO-LSTM
# with rl-starter-files' settings, under time_to_solve.yaml's protocol (each row and seed alone on the machine,
# seeds 0-4). Rule fixed before any run, in soc_speed.md.
name: time_to_solve_batch
description: SOC with 64 (the preset) and 128 sequences per update and PPO-LSTM, time to a first evaluation of 0.8 on DoorKey-6x6.
algorithms:
  - SOC
  - {name: SOC, label: "SOC batch 2560", training: {train_batch_size_per_learner: 2560}}
  - PPO-MiniGrid
environments:
  - {name: MiniGrid-DoorKey-6x6-v0, label: DoorKey-6x6, preset: minigrid-doorkey}
seeds: [0, 1, 2, 3, 4]
budget_env_steps: 500000
evaluation: {interval_env_steps: 10000, episodes: 20, explore: true, stop_at_return: 0.8}
resources: {max_concurrent_trials: 1}
checkpoint: {every_evaluations: 1000, num_to_keep: 1, replay_buffer: false}
max_failures: 0
