# The DoorKey search's levers (benchmarks/results/search_doorkey.md), a row each: SOC on DoorKey-6x6 from the minigrid-doorkey preset, on the near search's seeds
# (100-101, never used to report), budget and evaluation, so each row reads beside the search's points. Rows, one
# lever each: the preset (the baseline, on the code that follows the seed); a doubled replay ratio; the doubled
# replay ratio with every network reset each 100k env steps sampled (Nikishin et al. 2022; D'Oro et al. 2023:
# resets let a higher replay ratio keep learning; 100k is the buffer's capacity, so each generation of networks
# learns from a buffer it did not fill alone); a doubled lr with a doubled batch (two settings changed together:
# the larger-lr-with-larger-batches lever). Rows and rule (search_doorkey.md, "Levers") fixed before any run.
name: levers_doorkey
description: SOC on MiniGrid-DoorKey-6x6 from the minigrid-doorkey preset, one lever a row (replay ratio 64, with resets every 100k, lr 1e-3 with batch 2560), search seeds 100-101, 300k env steps.
algorithms:
  - name: SOC
    label: "SOC preset"
    training: {replay_ratio: 32}  # the preset's value when these rows ran; the preset takes 64 since (presets.py)
  - name: SOC
    label: "SOC replay 64"
    training: {replay_ratio: 64}
  - name: SOC
    label: "SOC replay 64 resets 100k"
    training: {replay_ratio: 64, reset_interval_env_steps: 100000}
  - name: SOC
    label: "SOC lr 1e-3 batch 2560"
    training: {lr: 0.001, train_batch_size_per_learner: 2560}
environments:
  - {name: MiniGrid-DoorKey-6x6-v0, label: DoorKey-6x6, preset: minigrid-doorkey}
seeds: [100, 101]
budget_env_steps: 300000
evaluation: {interval_env_steps: 10000, episodes: 20, explore: true}
resources: {num_env_runners: 0, max_concurrent_trials: 2}
checkpoint: {every_evaluations: 5, num_to_keep: 1}
