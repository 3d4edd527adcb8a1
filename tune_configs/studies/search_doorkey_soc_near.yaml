# DoorKey search (benchmarks/results/search_doorkey.md), second search: Optuna's TPE near the minigrid-doorkey preset, starting from the preset itself. The
# first search (search_doorkey_soc.yaml) drew 13 settings at once across wide ranges; none of its first five
# points learned DoorKey-6x6 in 300k, all far worse than the preset (search_doorkey.md). Here the space is the
# eight settings that plausibly govern speed, each within a few-fold of the preset's value, the options and
# mechanisms kept at the preset's; the first point is the preset, so every other point is judged beside it.
# Search seeds 100-101 (never used to report); the objective is the normalised AUC so far. ASHA cuts from 100k:
# at 50k the preset's evaluations are still 0.00-0.35 across seeds (reproduction_doorkey, options_study
# section 4), so a cut there would rank mostly seeds. OC gets the same budget (search_doorkey_oc_near.yaml).
name: search_doorkey_soc_near
description: SOC on DoorKey-6x6, Optuna TPE near the preset (lr, replay, batch, targets, entropy, options' epsilon and margin), from the preset; 24 points x 2 seeds, 300k env steps, ASHA from 100k.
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
