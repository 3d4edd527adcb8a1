# Moving Bandits study (benchmarks/results/moving_bandits_study.md) screen, step 1: does the authors' Moving Bandits (cradol's task: goals on a circle, goal 0 always
# pays, its index and 10 noise values in the observation) get learned at 5 and 25 goals with the shipped
# preset, where the redrawn task is not (reproduction_moving_bandits: V 0.25-0.35 at 200k)?
# Screen seeds 100-101, never used to report a confirmation.
name: study_mb_variant
description: SOC and OC on the authors' MovingBandits-v0 with 2, 5 and 25 goals, preset moving-bandits, 2 screen seeds, 100k env steps.
algorithms: [SOC, OC]
environments:
  - {name: MovingBandits-v0, preset: moving-bandits, env_config: {variant: authors, num_goals: 2}}
  - {name: MovingBandits-v0, preset: moving-bandits, env_config: {variant: authors, num_goals: 5}}
  - {name: MovingBandits-v0, preset: moving-bandits, env_config: {variant: authors, num_goals: 25}}
seeds: [100, 101]
budget_env_steps: 100000
evaluation: {interval_env_steps: 10000, episodes: 20, explore: true}
resources: {num_env_runners: 0, max_concurrent_trials: 2}
checkpoint: {every_evaluations: 5, num_to_keep: 1}
report: {auc_versus: num_goals}
