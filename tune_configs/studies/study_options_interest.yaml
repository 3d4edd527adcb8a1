# Options study (benchmarks/results/options_study.md), tenth screen: interest functions (Khetarpal et al. 2020), the candidate of options_study.md section 1
# left for when lasting options still do not divide, which is where section 20 left the study (durations met on
# DoorKey-6x6, division in 1 of 5 seeds). An interest I(s, omega) reweights the policy over options where one is
# chosen, and is trained there towards the options with the higher value, so an option can be kept out of the
# states where another does better. Rows: section 14's prior 1 normalised row on today's preset (replay ratio 64
# since 4d00b08, so it is rerun here as the baseline), and the same with interest_functions; SOC and OC alike.
# Rows and rule (options_study.md section 21) fixed before any run.
name: study_options_interest
description: SOC and OC on MiniGrid-DoorKey-5x5, section 14's learned xi for 4-step options with the prior at weight 1 on the normalised termination advantage, with and without interest functions, 3 screen seeds, 100k env steps.
algorithms:
  - name: SOC
    label: "SOC prior 1 normalised"
    training: {target_option_duration: 4, termination_prior_weight: 1.0, normalize_termination_advantage: true}
  - name: SOC
    label: "SOC prior 1 normalised interest"
    training: {target_option_duration: 4, termination_prior_weight: 1.0, normalize_termination_advantage: true, interest_functions: true}
  - name: OC
    label: "OC prior 1 normalised"
    training: {target_option_duration: 4, termination_prior_weight: 1.0, normalize_termination_advantage: true}
  - name: OC
    label: "OC prior 1 normalised interest"
    training: {target_option_duration: 4, termination_prior_weight: 1.0, normalize_termination_advantage: true, interest_functions: true}
environments:
  - {name: MiniGrid-DoorKey-5x5-v0, label: DoorKey-5x5, preset: minigrid-doorkey}
seeds: [100, 101, 102]
budget_env_steps: 100000
evaluation: {interval_env_steps: 10000, episodes: 20, explore: true}
resources: {num_env_runners: 0, max_concurrent_trials: 2}
checkpoint: {every_evaluations: 5, num_to_keep: 1}
