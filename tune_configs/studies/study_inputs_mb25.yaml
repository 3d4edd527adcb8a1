# state_abstraction.md section 6: the three mechanism inputs on the authors' Moving Bandits with 25 goals, the
# task built to reward ignoring distractors (24 unpaid goals and 10 noise features at fixed places). Each input
# (whole: the thesis's; split: a slice of W^V x per mechanism; tokens: an attention per mechanism over the env's
# parts, agent, each goal, index, noise) beside its mask ablation (top_k 4), and OC; the reproduction's protocol
# (preset moving-bandits, gamma 0.95, 300k env steps: its curves leave 0.2-0.3 only after 150k) on screen seeds.
# Rule fixed before any run, in section 6.
name: study_inputs_mb25
description: SOC with whole, split and token inputs, each at top_k 3 and 4, and OC on the authors' MovingBandits-v0 with 25 goals, gamma 0.95, seeds 100-102, 300k env steps.
algorithms:
  - {name: SOC, label: "SOC tokens", training: {mechanism_inputs: tokens}}
  - {name: SOC, label: "SOC tokens top_k 4", training: {mechanism_inputs: tokens, top_k: 4}}
  - SOC
  - {name: SOC, label: "SOC top_k 4", training: {top_k: 4}}
  - OC
  - {name: SOC, label: "SOC split", training: {mechanism_inputs: split}}
  - {name: SOC, label: "SOC split top_k 4", training: {mechanism_inputs: split, top_k: 4}}
environments:
  - {name: MovingBandits-v0, label: authors-25, preset: moving-bandits, env_config: {variant: authors, num_goals: 25}}
training: {gamma: 0.95}
seeds: [100, 101, 102]
budget_env_steps: 300000
evaluation: {interval_env_steps: 10000, episodes: 20, explore: true}
resources: {num_env_runners: 0, max_concurrent_trials: 2}
checkpoint: {every_evaluations: 2, num_to_keep: 1}
