# CartPole study (benchmarks/results/cartpole.md), "Defaults at any reward scale", second screen: a learned
# temperature that can reach the return's scale. In the first screen's first trial alpha, learned from 1e-3 at
# alpha_lr 5e-4 with one update per 40 env steps, could move at most about 3.5x in 100k env steps. Rows, one
# change each from the first screen's "target_entropy auto" rows: alpha starting at 1 (SAC's usual start), or
# alpha learned 10x faster (alpha_lr 5e-3); SOC and OC; CartPole-v1 with its rewards x1, x100 and x0.01; the
# first screen's seeds, budget and evaluation, so its fixed-alpha and PPO-LSTM rows are this screen's baseline.
# Rule fixed before any run, in cartpole.md.
name: study_reward_scale_temperature
description: SOC and OC with a learned alpha started at 1 or learned 10x faster, on CartPole-v1 with rewards x1, x100 and x0.01, 3 seeds, 100k env steps.
algorithms:
  - {name: SOC, label: "SOC target_entropy auto alpha 1", training: {target_entropy: auto, alpha: 1.0}}
  - {name: SOC, label: "SOC target_entropy auto alpha_lr 5e-3", training: {target_entropy: auto, alpha_lr: 0.005}}
  - {name: OC, label: "OC target_entropy auto alpha 1", training: {target_entropy: auto, alpha: 1.0}}
  - {name: OC, label: "OC target_entropy auto alpha_lr 5e-3", training: {target_entropy: auto, alpha_lr: 0.005}}
environments:
  - {name: "benchmarks.reward_scale:ScaledCartPole", label: "CartPole x1", env_config: {scale: 1.0}}
  - {name: "benchmarks.reward_scale:ScaledCartPole", label: "CartPole x100", env_config: {scale: 100.0}}
  - {name: "benchmarks.reward_scale:ScaledCartPole", label: "CartPole x0.01", env_config: {scale: 0.01}}
seeds: [0, 1, 2]
budget_env_steps: 100000
evaluation: {interval_env_steps: 10000, episodes: 10, explore: true}
resources: {num_env_runners: 0, max_concurrent_trials: 2}
checkpoint: {every_evaluations: 5, num_to_keep: 1}
