# soc_speed.md, "Fewer, larger updates": SOC with the minigrid-doorkey preset (replay ratio 64, batches of 64
# sequences of 20 steps) beside the same with 128 and 256 sequences per update at the same replay ratio, so 1/2 and
# 1/4 of the gradient steps per env step (lr unchanged). An update's cost is half fixed overhead at 64 sequences,
# so these train more env steps per second if they learn as well. DoorKey-5x5 at state_abstraction.md section 3's
# protocol (seeds 100-103, 100k env steps, 20 sampled evaluation episodes every 10k). Rule fixed before any run,
# in soc_speed.md.
name: study_update_batch
description: SOC with 64 (the preset), 128 and 256 sequences per update at replay ratio 64 on MiniGrid-DoorKey-5x5, preset minigrid-doorkey, seeds 100-103, 100k env steps.
algorithms:
  - SOC
  - {name: SOC, label: "SOC batch 2560", training: {train_batch_size_per_learner: 2560}}
  - {name: SOC, label: "SOC batch 5120", training: {train_batch_size_per_learner: 5120}}
environments:
  - {name: MiniGrid-DoorKey-5x5-v0, label: DoorKey-5x5, preset: minigrid-doorkey}
seeds: [100, 101, 102, 103]
budget_env_steps: 100000
evaluation: {interval_env_steps: 10000, episodes: 20, explore: true}
resources: {num_env_runners: 0, max_concurrent_trials: 2}
checkpoint: {every_evaluations: 5, num_to_keep: 1}
