# Options study (benchmarks/results/options_study.md), ninth screen: section 16 found that options divide DoorKey where Q_psi tells them apart and not
# otherwise, whatever pi_Omega's rule. The centred diversity reward is the one lever measured that divided on
# every run (sections 9 and 11: 3 of 3 screen runs, 2 of 2 DoorKey-6x6 seeds) but it cost a DoorKey-6x6 seed its
# V beside the unnormalised prior at weight 0.1. Section 15's row (the prior at weight 1 on the normalised
# advantage) kept V 0.96 on every seed. Rows one change apart from section 14's prior 1 normalised rows: the
# centred diversity reward at section 9's lambda 0.01. SOC and OC alike. Rows and rule (options_study.md
# section 17) fixed before any run.
name: study_options_normalised_centred
description: SOC and OC on MiniGrid-DoorKey-5x5, section 14's learned xi for 4-step options with the prior at weight 1 on the normalised termination advantage, and the centred diversity reward at lambda 0.01, 3 screen seeds, 100k env steps.
algorithms:
  - name: SOC
    label: "SOC prior 1 normalised centred diversity 0.01"
    training: {target_option_duration: 4, termination_prior_weight: 1.0, normalize_termination_advantage: true, option_diversity: 0.01, option_diversity_centred: true}
  - name: OC
    label: "OC prior 1 normalised centred diversity 0.01"
    training: {target_option_duration: 4, termination_prior_weight: 1.0, normalize_termination_advantage: true, option_diversity: 0.01, option_diversity_centred: true}
environments:
  - {name: MiniGrid-DoorKey-5x5-v0, label: DoorKey-5x5, preset: minigrid-doorkey}
seeds: [100, 101, 102]
budget_env_steps: 100000
evaluation: {interval_env_steps: 10000, episodes: 20, explore: true}
resources: {num_env_runners: 0, max_concurrent_trials: 2}
checkpoint: {every_evaluations: 5, num_to_keep: 1}
