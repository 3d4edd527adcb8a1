# Options study (benchmarks/results/options_study.md), fourth screen: the learned margin for 4-step options held, and beta's loss gains a KL divergence from a
# Bernoulli(1/4) prior (termination_prior_weight c), so that beta's optimum lies between 0 and 1,
# sigmoid(logit(1/4) - (A + xi) / c), where eq. 3.18 alone sends it to one or the other and beta's mean swings
# between 0.01 and 0.9 within a run (options_study.md section 4). c 0.01 and 0.1, a decade apart, fixed before any
# run; SOC and OC with the same change. The baseline rows (SOC and OC duration 4) are study_options_screen's: the
# same seeds, budget and evaluation. Rows and the confirmation rule (options_study.md section 7) fixed before any run.
name: study_options_prior
description: SOC and OC on MiniGrid-DoorKey-5x5, learned xi for 4-step options with a Bernoulli(1/4) prior on beta (weight 0.01 or 0.1), 3 screen seeds, 100k env steps.
algorithms:
  - {name: SOC, label: "SOC duration 4 prior 0.01", training: {target_option_duration: 4, termination_prior_weight: 0.01}}
  - {name: SOC, label: "SOC duration 4 prior 0.1", training: {target_option_duration: 4, termination_prior_weight: 0.1}}
  - {name: OC, label: "OC duration 4 prior 0.01", training: {target_option_duration: 4, termination_prior_weight: 0.01}}
  - {name: OC, label: "OC duration 4 prior 0.1", training: {target_option_duration: 4, termination_prior_weight: 0.1}}
environments:
  - {name: MiniGrid-DoorKey-5x5-v0, label: DoorKey-5x5, preset: minigrid-doorkey}
seeds: [100, 101, 102]
budget_env_steps: 100000
evaluation: {interval_env_steps: 10000, episodes: 20, explore: true}
resources: {num_env_runners: 0, max_concurrent_trials: 2}
checkpoint: {every_evaluations: 5, num_to_keep: 1}
