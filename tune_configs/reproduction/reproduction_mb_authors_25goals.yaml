# Moving Bandits study (benchmarks/results/moving_bandits_study.md), thesis Figs 5-6 and 5-7 on the authors' Moving Bandits (cradol/cradol's task, variant: authors)
# with 25 goals. Settings chosen by the screens of benchmarks/results/moving_bandits_study.md and fixed
# before this file ran: preset moving-bandits with the thesis's gamma 0.95 (the screens' best SOC row; the
# library's 0.99 makes a uniform policy's entropy bonus worth up to 0.80 here). Budgets per goal count,
# fixed before any confirmation run: 2 goals 100k, 5 goals 150k, 25 goals 300k env steps. OC is SOC with
# state_abstraction false; at 5 and 25 goals SOC with top_k = num_mechanisms (4) is the causal row: every
# option reads every mechanism, no attention bottleneck. Seeds 0-4 (the screens used 100 and up).
name: reproduction_mb_authors_25goals
description: SOC vs OC on the authors' MovingBandits-v0 with 25 goals, gamma 0.95, 5 seeds, 300000 env steps.
algorithms:
  - SOC
  - OC
  - {name: SOC, label: "SOC top_k=4 (no bottleneck)", training: {top_k: 4}}
environments:
  - {name: MovingBandits-v0, label: authors-25, preset: moving-bandits, env_config: {variant: authors, num_goals: 25}}
training: {gamma: 0.95}
seeds: [0, 1, 2, 3, 4]
budget_env_steps: 300000
evaluation: {interval_env_steps: 10000, episodes: 20, explore: true}
resources: {num_env_runners: 0, max_concurrent_trials: 2}
checkpoint: {every_evaluations: 2, num_to_keep: 1}
