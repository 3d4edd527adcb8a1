# Options study (benchmarks/results/options_study.md), seventh screen: the prior on beta in the advantage's own units. options_study.md section 13 measured
# the termination advantage A at DoorKey's sub-task boundaries: right-signed (-0.004 to -0.007 against about 0
# elsewhere) but ~15 times smaller than the prior's weight c 0.1, so beta = sigmoid(logit(1/4) - (A + xi) / c)
# moves by 3-8% where a sub-task ends. normalize_termination_advantage divides A by its batch spread (xi is then
# in spread units); with c 1 a boundary's A / spread of -0.3 to -0.9 would move beta from 0.25 to 0.3-0.45.
# Rows one change apart from section 7's prior 0.1 rows (normalisation), then c 0.1 -> 1; SOC and OC alike. The
# baseline rows are study_options_prior's: the same seeds, budget and evaluation. Rows and rule (options_study.md
# section 14) fixed before any run.
name: study_options_normalised_prior
description: SOC and OC on MiniGrid-DoorKey-5x5, learned xi for 4-step options, the Bernoulli(1/4) prior on beta with the termination advantage normalised by its batch spread (prior weight 0.1 or 1), 3 screen seeds, 100k env steps.
algorithms:
  - name: SOC
    label: "SOC duration 4 prior 0.1 normalised"
    training: {target_option_duration: 4, termination_prior_weight: 0.1, normalize_termination_advantage: true}
  - name: SOC
    label: "SOC duration 4 prior 1 normalised"
    training: {target_option_duration: 4, termination_prior_weight: 1.0, normalize_termination_advantage: true}
  - name: OC
    label: "OC duration 4 prior 0.1 normalised"
    training: {target_option_duration: 4, termination_prior_weight: 0.1, normalize_termination_advantage: true}
  - name: OC
    label: "OC duration 4 prior 1 normalised"
    training: {target_option_duration: 4, termination_prior_weight: 1.0, normalize_termination_advantage: true}
environments:
  - {name: MiniGrid-DoorKey-5x5-v0, label: DoorKey-5x5, preset: minigrid-doorkey}
seeds: [100, 101, 102]
budget_env_steps: 100000
evaluation: {interval_env_steps: 10000, episodes: 20, explore: true}
resources: {num_env_runners: 0, max_concurrent_trials: 2}
checkpoint: {every_evaluations: 5, num_to_keep: 1}
