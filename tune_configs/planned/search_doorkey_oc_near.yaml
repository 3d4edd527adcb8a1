# DoorKey search (benchmarks/results/search_doorkey.md): OC's twin of search_doorkey_soc_near.yaml, the same space, start point (the preset), seeds, budget,
# objective and ASHA, so that SOC and OC get the same search budget near the preset they share.
name: search_doorkey_oc_near
description: OC on DoorKey-6x6, Optuna TPE near the preset (lr, replay, batch, targets, entropy, options' epsilon and margin), from the preset; 24 points x 2 seeds, 300k env steps, ASHA from 100k.
algorithms: [OC]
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
    lr: {loguniform: [0.00025, 0.002]}
    replay_ratio: {choice: [16, 32, 64]}
    train_batch_size_per_learner: {choice: [640, 1280, 2560]}
    tau: {loguniform: [0.02, 0.2]}
    td_lambda: {uniform: [0.8, 0.97]}
    alpha: {loguniform: [0.0003, 0.003]}
    option_epsilon: {uniform: [0.02, 0.2]}
    termination_margin: {loguniform: [0.001, 0.005]}
  start_points:
    # the minigrid-doorkey preset with the library's defaults (presets.py, SOCConfig)
    - {lr: 0.0005, replay_ratio: 32, train_batch_size_per_learner: 1280, tau: 0.05, td_lambda: 0.9, alpha: 0.001,
       option_epsilon: 0.1, termination_margin: 0.002}
  scheduler: {type: asha, grace_period_env_steps: 100000, reduction_factor: 3}
resources: {num_env_runners: 0, max_concurrent_trials: 2}
checkpoint: {every_evaluations: 5, num_to_keep: 1}
