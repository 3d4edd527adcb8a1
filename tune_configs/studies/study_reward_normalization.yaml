# cartpole.md "Defaults at any reward scale", third candidate: the replayed rewards divided by the running
# standard deviation of the env's discounted returns (normalize_rewards; the reward scaling of Engstrom et al.
# 2020). One change from the first screen's fixed-alpha SOC and OC rows; CartPole-v1 with its rewards x1, x100
# and x0.01; the first screen's seeds, budget and evaluation, so its fixed-alpha and PPO-LSTM rows are this
# screen's baseline. Rule fixed before any run, in cartpole.md.
name: study_reward_normalization
description: SOC and OC with normalize_rewards on CartPole-v1 with rewards x1, x100 and x0.01, 3 seeds, 100k env steps.
algorithms:
  - {name: SOC, label: "SOC normalize_rewards", training: {normalize_rewards: true}}
  - {name: OC, label: "OC normalize_rewards", training: {normalize_rewards: true}}
environments:
  - {name: "benchmarks.reward_scale:ScaledCartPole", label: "CartPole x1", env_config: {scale: 1.0}}
  - {name: "benchmarks.reward_scale:ScaledCartPole", label: "CartPole x100", env_config: {scale: 100.0}}
  - {name: "benchmarks.reward_scale:ScaledCartPole", label: "CartPole x0.01", env_config: {scale: 0.01}}
seeds: [0, 1, 2]
budget_env_steps: 100000
evaluation: {interval_env_steps: 10000, episodes: 10, explore: true}
resources: {num_env_runners: 0, max_concurrent_trials: 2}
checkpoint: {every_evaluations: 5, num_to_keep: 1}
