# Options study (benchmarks/results/options_study.md) confirmation of the sixth screen: its "SOC prior 0.1 centred diversity 0.003" row on DoorKey-6x6,
# seeds 0-4, 500k env steps, the evaluation protocol of sections 4, 8 and 11 (20 sampled episodes every 10k), run
# from a frozen worktree of code before ed52a7a so that its evaluation is theirs (options_study.md section 10).
# Row and adoption rule (options_study.md section 12) fixed before any run; it runs only if the screen's rule
# sends the row here.
name: study_options_prior_centred_small_doorkey
description: SOC on MiniGrid-DoorKey-6x6, 4-step options held by a Bernoulli(1/4) prior on beta (weight 0.1) with a centred diversity reward (lambda 0.003), seeds 0-4, 500k env steps.
algorithms:
  - {name: SOC, label: "SOC prior 0.1 centred diversity 0.003", training: {target_option_duration: 4, termination_prior_weight: 0.1, option_diversity: 0.003, option_diversity_centred: true}}
environments:
  - {name: MiniGrid-DoorKey-6x6-v0, label: DoorKey-6x6, preset: minigrid-doorkey}
seeds: [0, 1, 2, 3, 4]
budget_env_steps: 500000
evaluation: {interval_env_steps: 10000, episodes: 20, explore: true}
resources: {num_env_runners: 0, max_concurrent_trials: 2}
checkpoint: {every_evaluations: 5, num_to_keep: 1}
