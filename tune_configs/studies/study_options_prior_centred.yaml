# Options study (benchmarks/results/options_study.md), fifth screen: the prior on beta that holds 4-step options (study_options_prior's "duration 4 prior 0.1",
# confirmed on DoorKey-6x6 for V and duration but with one option owning every sub-task, options_study.md
# section 8), plus the diversity reward centred on its batch mean (lambda 0.01 or 0.1), which pays a step for
# using the option its state names. Each row differs from the prior 0.1 row of the same algorithm by the centred
# reward alone, the 0.1 rows from the 0.01 rows by lambda alone; SOC and OC with the same change; the same screen
# seeds, budget and evaluation as study_options_prior. Rows and the confirmation rule (options_study.md section 9)
# fixed before any run.
name: study_options_prior_centred
description: SOC and OC on MiniGrid-DoorKey-5x5, 4-step options held by a Bernoulli(1/4) prior on beta (weight 0.1) with a centred diversity reward (lambda 0.01 or 0.1), 3 screen seeds, 100k env steps.
algorithms:
  - {name: SOC, label: "SOC prior 0.1 centred diversity 0.01", training: {target_option_duration: 4, termination_prior_weight: 0.1, option_diversity: 0.01, option_diversity_centred: true}}
  - {name: SOC, label: "SOC prior 0.1 centred diversity 0.1", training: {target_option_duration: 4, termination_prior_weight: 0.1, option_diversity: 0.1, option_diversity_centred: true}}
  - {name: OC, label: "OC prior 0.1 centred diversity 0.01", training: {target_option_duration: 4, termination_prior_weight: 0.1, option_diversity: 0.01, option_diversity_centred: true}}
  - {name: OC, label: "OC prior 0.1 centred diversity 0.1", training: {target_option_duration: 4, termination_prior_weight: 0.1, option_diversity: 0.1, option_diversity_centred: true}}
environments:
  - {name: MiniGrid-DoorKey-5x5-v0, label: DoorKey-5x5, preset: minigrid-doorkey}
seeds: [100, 101, 102]
budget_env_steps: 100000
evaluation: {interval_env_steps: 10000, episodes: 20, explore: true}
resources: {num_env_runners: 0, max_concurrent_trials: 2}
checkpoint: {every_evaluations: 5, num_to_keep: 1}
