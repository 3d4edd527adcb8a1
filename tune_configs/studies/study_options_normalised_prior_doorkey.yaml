# Options study (benchmarks/results/options_study.md) confirmation of the seventh screen: its "SOC duration 4 prior 1 normalised" row on DoorKey-6x6, seeds
# 0-4, 500k env steps, the evaluation protocol of sections 4, 8 and 11 (20 sampled episodes every 10k), run from a
# frozen worktree of code before ed52a7a so that its evaluation is theirs (options_study.md section 10). Row and
# adoption rule (section 11's, restated in section 14) fixed before any run; the screen's rule sent the row here.
name: study_options_normalised_prior_doorkey
description: SOC on MiniGrid-DoorKey-6x6, learned xi for 4-step options, the Bernoulli(1/4) prior on beta at weight 1 with the termination advantage normalised by its batch spread, seeds 0-4, 500k env steps.
algorithms:
  - name: SOC
    label: "SOC duration 4 prior 1 normalised"
    training: {target_option_duration: 4, termination_prior_weight: 1.0, normalize_termination_advantage: true}
environments:
  - {name: MiniGrid-DoorKey-6x6-v0, label: DoorKey-6x6, preset: minigrid-doorkey}
seeds: [0, 1, 2, 3, 4]
budget_env_steps: 500000
evaluation: {interval_env_steps: 10000, episodes: 20, explore: true}
resources: {num_env_runners: 0, max_concurrent_trials: 2}
checkpoint: {every_evaluations: 5, num_to_keep: 1}
