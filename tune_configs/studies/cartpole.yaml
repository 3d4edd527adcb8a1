# CartPole study (benchmarks/results/cartpole.md): does SOC learn something that is not from the thesis? SOC and OC with the library's defaults (no
# preset) on gymnasium's CartPole-v1 beside PPO-LSTM (rl-starter-files' PPO settings), 3 seeds; the budget
# and protocol were fixed before any run.
name: cartpole
description: SOC, OC (library defaults) and PPO-LSTM on CartPole-v1, 3 seeds, 100k env steps.
algorithms: [SOC, OC, {name: PPO-MiniGrid, label: PPO-LSTM}]
environments: [CartPole-v1]
seeds: [0, 1, 2]
budget_env_steps: 100000
evaluation: {interval_env_steps: 10000, episodes: 10, explore: true}
resources: {num_env_runners: 0, max_concurrent_trials: 2}
checkpoint: {every_evaluations: 5, num_to_keep: 1}
