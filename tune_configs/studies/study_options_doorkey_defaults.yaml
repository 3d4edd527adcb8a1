# Options study (benchmarks/results/options_study.md): today's defaults (fixed xi 0.002) on the seeds that study_options_doorkey did not reach (2-4), the
# baseline that every DoorKey-6x6 confirmation's env steps to 0.8 are set beside. study_options_doorkey's
# learned-margin row was left at seeds 0-1 when the prior on beta superseded it (options_study.md sections 4, 7),
# and Tune resumes whole experiments, so its remaining default-settings trials run here: the same row, budget and
# evaluation (20 episodes every 10k, sampled), run from a frozen worktree of code before ed52a7a so that the
# evaluation is the first-20-to-end one of sections 2-8 (options_study.md section 10).
name: study_options_doorkey_defaults
description: SOC on MiniGrid-DoorKey-6x6 with today's defaults (fixed xi 0.002), seeds 2-4, 500k env steps.
algorithms:
  - {name: SOC, label: "SOC xi 0.002"}
environments:
  - {name: MiniGrid-DoorKey-6x6-v0, label: DoorKey-6x6, preset: minigrid-doorkey}
seeds: [2, 3, 4]
budget_env_steps: 500000
evaluation: {interval_env_steps: 10000, episodes: 20, explore: true}
resources: {num_env_runners: 0, max_concurrent_trials: 2}
checkpoint: {every_evaluations: 5, num_to_keep: 1}
