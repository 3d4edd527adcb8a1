# Options study (benchmarks/results/options_study.md) confirmation of the fourth screen's row (benchmarks/results/options_study.md section 7): the learned
# margin for 4-step options with a Bernoulli(1/4) prior on beta at weight 0.1, DoorKey-6x6, seeds 0-4, 500k env
# steps, the protocol of study_options_doorkey.yaml, whose "SOC xi 0.002" row (today's defaults, the same seeds)
# is the baseline for env steps to 0.8. Row, seeds, budget and the adoption rule (section 8) fixed before any run.
name: study_options_prior_doorkey
description: SOC on MiniGrid-DoorKey-6x6, a learned xi for 4-step options with a Bernoulli(1/4) prior on beta (weight 0.1), seeds 0-4, 500k env steps.
algorithms:
  - {name: SOC, label: "SOC duration 4 prior 0.1", training: {target_option_duration: 4, termination_prior_weight: 0.1}}
environments:
  - {name: MiniGrid-DoorKey-6x6-v0, label: DoorKey-6x6, preset: minigrid-doorkey}
seeds: [0, 1, 2, 3, 4]
budget_env_steps: 500000
evaluation: {interval_env_steps: 10000, episodes: 20, explore: true}
resources: {num_env_runners: 0, max_concurrent_trials: 2}
checkpoint: {every_evaluations: 5, num_to_keep: 1}
