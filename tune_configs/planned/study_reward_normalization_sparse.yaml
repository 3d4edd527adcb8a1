# cartpole.md "Defaults at any reward scale", third candidate's sparse-reward check: normalize_rewards serves every
# env without a preset, sparse ones too, so before it becomes that default it must not slow SOC or OC down on a
# sparse MiniGrid task. SOC and OC with the library's defaults (no preset), with and without normalize_rewards,
# on MiniGrid-DoorKey-5x5, seeds 0-2, 100k env steps, 20 sampled evaluation episodes every 10k. Run only if the
# CartPole screen (study_reward_normalization.yaml) passes its rule; rule fixed before any run, in cartpole.md.
name: study_reward_normalization_sparse
description: SOC and OC with the defaults, with and without normalize_rewards, on MiniGrid-DoorKey-5x5 with no preset, seeds 0-2, 100k env steps.
algorithms:
  - SOC
  - {name: SOC, label: "SOC normalize_rewards", training: {normalize_rewards: true}}
  - OC
  - {name: OC, label: "OC normalize_rewards", training: {normalize_rewards: true}}
environments:
  - {name: MiniGrid-DoorKey-5x5-v0, label: DoorKey-5x5}
seeds: [0, 1, 2]
budget_env_steps: 100000
evaluation: {interval_env_steps: 10000, episodes: 20, explore: true}
resources: {num_env_runners: 0, max_concurrent_trials: 2}
checkpoint: {every_evaluations: 5, num_to_keep: 1}
