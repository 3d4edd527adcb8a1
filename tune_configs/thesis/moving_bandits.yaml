# Thesis Figs 5-6 and 5-7: SOC vs OC on Moving Bandits as spurious goals are added.
# The report plots normalised AUC against the number of goals (auc_vs_num_goals.png).
name: moving_bandits
description: SOC vs OC on Moving Bandits with 2, 5 and 25 goals (one true goal), 10 seeds.
algorithms: [SOC, OC]
environments:
  - name: MovingBandits-v0
    preset: moving-bandits
    env_config: {num_goals: 2}
  - name: MovingBandits-v0
    preset: moving-bandits
    env_config: {num_goals: 5}
  - name: MovingBandits-v0
    preset: moving-bandits
    env_config: {num_goals: 25}
seeds: 10
budget_env_steps: 200000
evaluation:
  interval_env_steps: 5000
  episodes: 20
checkpoint:
  every_evaluations: 5
report:
  auc_versus: num_goals
