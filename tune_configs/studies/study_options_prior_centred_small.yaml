# Options study (benchmarks/results/options_study.md), sixth screen: section 11's confirmation of the prior with the centred diversity reward at lambda 0.01
# divided DoorKey-6x6 in both seeds run, with 3.7-4.1-step options, but seed 0 ended at V 0.48 (the prior alone:
# V 0.96 in 4 of 4 seeds, no division). Between the two lies a smaller lambda: this file's rows differ from
# study_options_prior_centred's lambda 0.01 rows of the same algorithm by lambda alone (0.01 -> 0.003); SOC and
# OC with the same change; the same screen seeds, budget and evaluation (run from a frozen worktree of code
# before ed52a7a, options_study.md section 10). Rows and the confirmation rule (options_study.md section 12)
# fixed before any run.
name: study_options_prior_centred_small
description: SOC and OC on MiniGrid-DoorKey-5x5, 4-step options held by a Bernoulli(1/4) prior on beta (weight 0.1) with a centred diversity reward at lambda 0.003, 3 screen seeds, 100k env steps.
algorithms:
  - {name: SOC, label: "SOC prior 0.1 centred diversity 0.003", training: {target_option_duration: 4, termination_prior_weight: 0.1, option_diversity: 0.003, option_diversity_centred: true}}
  - {name: OC, label: "OC prior 0.1 centred diversity 0.003", training: {target_option_duration: 4, termination_prior_weight: 0.1, option_diversity: 0.003, option_diversity_centred: true}}
environments:
  - {name: MiniGrid-DoorKey-5x5-v0, label: DoorKey-5x5, preset: minigrid-doorkey}
seeds: [100, 101, 102]
budget_env_steps: 100000
evaluation: {interval_env_steps: 10000, episodes: 20, explore: true}
resources: {num_env_runners: 0, max_concurrent_trials: 2}
checkpoint: {every_evaluations: 5, num_to_keep: 1}
