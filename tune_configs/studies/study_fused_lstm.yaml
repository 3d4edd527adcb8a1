# soc_speed.md, "Fewer, larger updates" and the fused LSTMs: SOC with the minigrid-doorkey preset and
# fused_lstm (the critics' and beta's LSTMs as one torch.lstm call each: equal to float rounding, not bit for
# bit), at the preset's batch and at 256 sequences per update; studies/study_update_batch.yaml's SOC row (the same
# preset, seeds and protocol; fused_lstm off is the same code path bit for bit) is the control. DoorKey-5x5,
# seeds 100-103, 100k env steps, 20 sampled evaluation episodes every 10k. Rule fixed before any run, in
# soc_speed.md.
name: study_fused_lstm
description: SOC with fused_lstm at 64 (the preset) and 256 sequences per update, replay ratio 64, on MiniGrid-DoorKey-5x5, preset minigrid-doorkey, seeds 100-103, 100k env steps.
algorithms:
  - {name: SOC, label: "SOC fused_lstm", training: {fused_lstm: true}}
  - {name: SOC, label: "SOC batch 5120 fused_lstm", training: {fused_lstm: true, train_batch_size_per_learner: 5120}}
environments:
  - {name: MiniGrid-DoorKey-5x5-v0, label: DoorKey-5x5, preset: minigrid-doorkey}
seeds: [100, 101, 102, 103]
budget_env_steps: 100000
evaluation: {interval_env_steps: 10000, episodes: 20, explore: true}
resources: {num_env_runners: 0, max_concurrent_trials: 2}
checkpoint: {every_evaluations: 5, num_to_keep: 1}
