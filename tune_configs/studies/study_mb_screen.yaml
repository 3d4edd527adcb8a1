# Moving Bandits study (benchmarks/results/moving_bandits_study.md) screen, step 2: on the authors' Moving Bandits with 5 goals, what each setting does for SOC, one
# change a row from the preset (the preset rows are study_mb_variant's, same seeds and protocol), and the
# causal rows: SOC with every mechanism active for every option (top_k = num_mechanisms: no attention
# bottleneck) and SOC with one W^P row shared by all options (JointP: no per-option abstraction). OC with
# the same change is the preset's OC row; "SOC with state_abstraction: false" is OC by construction.
# PPO-LSTM (rl-starter-files' settings) is the flat recurrent anchor. Screen seeds 100-101. The rows on
# capacity and updates (lr, replay ratio, width) are study_mb_screen_capacity.yaml.
name: study_mb_screen
description: SOC on the authors' MovingBandits-v0 with 5 goals, the causal rows, gamma and alpha one change a row from the preset, PPO-LSTM; 2 screen seeds, 100k env steps.
algorithms:
  - {name: SOC, label: "SOC top_k=4 (no bottleneck)", training: {top_k: 4}}
  - {name: SOC, label: "SOC JointP", training: {sharing: [JointP]}}
  - {name: SOC, label: "SOC gamma 0.95", training: {gamma: 0.95}}
  - {name: SOC, label: "SOC alpha 1e-3", training: {alpha: 0.001}}
  - {name: PPO-MiniGrid, label: PPO-LSTM}
environments:
  - {name: MovingBandits-v0, label: authors-5, preset: moving-bandits, env_config: {variant: authors, num_goals: 5}}
seeds: [100, 101]
budget_env_steps: 100000
evaluation: {interval_env_steps: 10000, episodes: 20, explore: true}
resources: {num_env_runners: 0, max_concurrent_trials: 2}
checkpoint: {every_evaluations: 5, num_to_keep: 1}
