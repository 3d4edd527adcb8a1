# CartPole study (benchmarks/results/cartpole.md), "Pendulum-v1 beside RLlib's SAC": continuous actions and
# rewards in [-16.3, 0] per step, a scale the fixed alpha was not sized for. Rows: SOC and OC with the library's
# defaults and with a learned temperature per option (target_entropy: auto), RLlib's own SAC with its defaults
# (RLlib-SAC) and RLlib's PPO with an LSTM and its defaults (PPO), no preset, 3 seeds, 50k env steps (RLlib's
# own Pendulum SAC example asks for -250 within 20k). Rule fixed before any run, in cartpole.md.
name: study_pendulum
description: SOC and OC with a fixed and a learned alpha, RLlib's SAC and PPO-LSTM on Pendulum-v1, 3 seeds, 50k env steps.
algorithms:
  - SOC
  - {name: SOC, label: "SOC target_entropy auto", training: {target_entropy: auto}}
  - OC
  - {name: OC, label: "OC target_entropy auto", training: {target_entropy: auto}}
  - RLlib-SAC
  - {name: PPO, label: PPO-LSTM}
environments: [Pendulum-v1]
seeds: [0, 1, 2]
budget_env_steps: 50000
evaluation: {interval_env_steps: 5000, episodes: 10, explore: true}
resources: {num_env_runners: 0, max_concurrent_trials: 2}
checkpoint: {every_evaluations: 5, num_to_keep: 1}
