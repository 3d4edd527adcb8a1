# DoorKey study (benchmarks/results/doorkey_study.md) screen: SOC's update schedule (gradient steps per env step) on DoorKey-5x5, library defaults.
# Replay ratio = trained transitions per env step; one update trains train_batch_size_per_learner of them.
name: study_schedule_screen
description: SOC on MiniGrid-DoorKey-5x5 with three update schedules, 3 seeds, 50k env steps.
algorithms:
  - {name: SOC, label: "64x20 ratio 32 (1 update / 40 steps)"}
  - {name: SOC, label: "16x20 ratio 32 (1 update / 10 steps)", training: {train_batch_size_per_learner: 320}}
  - name: SOC
    label: "5x20 ratio 100 (thesis: 1 update / step)"
    training: {train_batch_size_per_learner: 100, replay_ratio: 100}
environments:
  - {name: MiniGrid-DoorKey-5x5-v0, label: DoorKey-5x5, preset: minigrid-doorkey}
seeds: [0, 1, 2]
budget_env_steps: 50000
evaluation: {interval_env_steps: 5000, episodes: 10}
resources: {num_env_runners: 0, max_concurrent_trials: 2}
checkpoint: {every_evaluations: 2, num_to_keep: 1}
