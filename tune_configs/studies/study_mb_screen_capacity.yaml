# Moving Bandits study (benchmarks/results/moving_bandits_study.md) screen, step 3: on the authors' Moving Bandits with 5 goals, the settings of capacity and updates,
# one change a row from the preset (the preset rows are study_mb_variant's, same seeds and protocol).
name: study_mb_screen_capacity
description: SOC on the authors' MovingBandits-v0 with 5 goals, lr, replay ratio and width one change a row from the preset; 2 screen seeds, 100k env steps.
algorithms:
  - {name: SOC, label: "SOC lr 1e-3", training: {lr: 0.001}}
  - {name: SOC, label: "SOC replay_ratio 64", training: {replay_ratio: 64}}
  - {name: SOC, label: "SOC width x2", training: {mechanism_hidden_size: 12, critic_hidden_size: 64, encoder_hidden_size: 128}}
environments:
  - {name: MovingBandits-v0, label: authors-5, preset: moving-bandits, env_config: {variant: authors, num_goals: 5}}
seeds: [100, 101]
budget_env_steps: 100000
evaluation: {interval_env_steps: 10000, episodes: 20, explore: true}
resources: {num_env_runners: 0, max_concurrent_trials: 2}
checkpoint: {every_evaluations: 5, num_to_keep: 1}
