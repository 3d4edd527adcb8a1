# Options study (benchmarks/results/options_study.md), third screen: the diversity reward centred on its batch mean (option_diversity_centred), so that its
# mean, lambda I(omega; s) >= 0 a step, no longer pays the critics for staying in the episode; then a tenfold
# lambda, which the uncentred bonus could not take (0.1 nats a step once options divide outweighs DoorKey's goal
# reward over gamma 0.99's horizon). Rows 1 and 3 differ from study_options_division's diversity rows by the
# centring alone, rows 2 and 4 from rows 1 and 3 by lambda alone. The learned margin for 4-step options kept; the
# same screen seeds, budget and evaluation. Rows and the confirmation rule (options_study.md section 6) fixed
# before any run.
name: study_options_centred
description: SOC and OC on MiniGrid-DoorKey-5x5, learned xi for 4-step options with a centred diversity reward (lambda 0.01 or 0.1), 3 screen seeds, 100k env steps.
algorithms:
  - {name: SOC, label: "SOC duration 4 centred diversity 0.01", training: {target_option_duration: 4, option_diversity: 0.01, option_diversity_centred: true}}
  - {name: SOC, label: "SOC duration 4 centred diversity 0.1", training: {target_option_duration: 4, option_diversity: 0.1, option_diversity_centred: true}}
  - {name: OC, label: "OC duration 4 centred diversity 0.01", training: {target_option_duration: 4, option_diversity: 0.01, option_diversity_centred: true}}
  - {name: OC, label: "OC duration 4 centred diversity 0.1", training: {target_option_duration: 4, option_diversity: 0.1, option_diversity_centred: true}}
environments:
  - {name: MiniGrid-DoorKey-5x5-v0, label: DoorKey-5x5, preset: minigrid-doorkey}
seeds: [100, 101, 102]
budget_env_steps: 100000
evaluation: {interval_env_steps: 10000, episodes: 20, explore: true}
resources: {num_env_runners: 0, max_concurrent_trials: 2}
checkpoint: {every_evaluations: 5, num_to_keep: 1}
