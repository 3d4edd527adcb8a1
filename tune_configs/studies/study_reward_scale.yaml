# cartpole.md "Defaults at any reward scale": the library's defaults for an env without a preset keep a fixed
# alpha sized for returns in [0, 1] and do not learn CartPole-v1. Rows: SOC and OC with the defaults, and each
# with a learned temperature per option (target_entropy: auto, SAC's scale-free choice), beside PPO-LSTM
# (rl-starter-files' settings), on CartPole-v1 with its rewards x1, x100 and x0.01 (benchmarks/reward_scale.py),
# 3 seeds, 100k env steps. Rule fixed before any run, in cartpole.md.
name: study_reward_scale
description: SOC and OC with a fixed and a learned alpha, and PPO-LSTM, on CartPole-v1 with rewards x1, x100 and x0.01, 3 seeds, 100k env steps.
algorithms:
  - SOC
  - {name: SOC, label: "SOC target_entropy auto", training: {target_entropy: auto}}
  - OC
  - {name: OC, label: "OC target_entropy auto", training: {target_entropy: auto}}
  - {name: PPO-MiniGrid, label: PPO-LSTM}
environments:
  - {name: "benchmarks.reward_scale:ScaledCartPole", label: "CartPole x1", env_config: {scale: 1.0}}
  - {name: "benchmarks.reward_scale:ScaledCartPole", label: "CartPole x100", env_config: {scale: 100.0}}
  - {name: "benchmarks.reward_scale:ScaledCartPole", label: "CartPole x0.01", env_config: {scale: 0.01}}
seeds: [0, 1, 2]
budget_env_steps: 100000
evaluation: {interval_env_steps: 10000, episodes: 10, explore: true}
resources: {num_env_runners: 0, max_concurrent_trials: 2}
checkpoint: {every_evaluations: 5, num_to_keep: 1}
