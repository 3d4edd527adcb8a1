# Options study (benchmarks/results/options_study.md) confirmation of the fifth screen: its "SOC prior 0.1 centred diversity 0.01" row (3 of 3 SOC runs met
# the option bar on DoorKey-5x5, options_study.md section 9) on DoorKey-6x6, seeds 0-4, 500k env steps, the
# evaluation protocol of sections 4 and 8 (20 sampled episodes every 10k), run from a frozen worktree of code
# before ed52a7a so that its evaluation is theirs (section 10). Row and adoption rule (options_study.md
# section 11) fixed before any run.
name: study_options_prior_centred_doorkey
description: SOC on MiniGrid-DoorKey-6x6, 4-step options held by a Bernoulli(1/4) prior on beta (weight 0.1) with a centred diversity reward (lambda 0.01), seeds 0-4, 500k env steps.
algorithms:
  - {name: SOC, label: "SOC prior 0.1 centred diversity 0.01", training: {target_option_duration: 4, termination_prior_weight: 0.1, option_diversity: 0.01, option_diversity_centred: true}}
environments:
  - {name: MiniGrid-DoorKey-6x6-v0, label: DoorKey-6x6, preset: minigrid-doorkey}
seeds: [0, 1, 2, 3, 4]
budget_env_steps: 500000
evaluation: {interval_env_steps: 10000, episodes: 20, explore: true}
resources: {num_env_runners: 0, max_concurrent_trials: 2}
checkpoint: {every_evaluations: 5, num_to_keep: 1}
