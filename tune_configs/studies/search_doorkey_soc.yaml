# DoorKey search (benchmarks/results/search_doorkey.md): Optuna's TPE over the settings that plausibly govern how fast SOC solves DoorKey-6x6, on search
# seeds 100-101 (never used to report), each sampled point trained on both. The objective is the normalised
# AUC so far (it rewards solving early); ASHA cuts weak trials from 50k env steps on. SOC and OC get the same
# search budget (points x seeds x env steps); OC has no mechanisms, so no num_mechanisms or top_k.
name: search_doorkey_soc
description: SOC on DoorKey-6x6, Optuna TPE over lr, replay, sequences, targets, entropy and options; 24 points x 2 seeds, 300k env steps, ASHA.
algorithms: [SOC]
environments:
  - {name: MiniGrid-DoorKey-6x6-v0, label: DoorKey-6x6, preset: minigrid-doorkey}
seeds: [100, 101]
budget_env_steps: 300000
evaluation: {interval_env_steps: 10000, episodes: 20, explore: true}
search:
  algorithm: optuna
  objective: auc_to_date
  num_samples: 24
  space:
    lr: {loguniform: [0.0002, 0.003]}
    replay_ratio: {choice: [16, 32, 64]}
    train_batch_size_per_learner: {choice: [640, 1280, 2560]}
    sequence_length: {choice: [10, 20, 40]}
    td_lambda: {uniform: [0.5, 0.97]}
    tau: {loguniform: [0.005, 0.2]}
    alpha: {loguniform: [0.0001, 0.01]}
    option_selection: {choice: [epsilon_greedy, boltzmann]}
    option_epsilon: {uniform: [0.01, 0.2]}
    termination_margin: {loguniform: [0.0005, 0.02]}
    num_options: {choice: [2, 3, 4]}
    num_mechanisms: {choice: [4, 6]}
    top_k: {choice: [2, 3, 4]}
  scheduler: {type: asha, grace_period_env_steps: 50000, reduction_factor: 3}
resources: {num_env_runners: 0, max_concurrent_trials: 2}
checkpoint: {every_evaluations: 5, num_to_keep: 1}
