# Thesis Table 5.6 and Figs 5-2..5-4: SOC against its baselines on the three MiniGrid domains.
# 6 algorithms x 3 domains x 10 seeds = 180 trials: a cluster job (see cluster/README.md).
# The thesis does not state its training budget; 500k env steps per run is ours.
name: minigrid_table
description: SOC, OC, A2C, A2C-RIM, recurrent SAC and PPO-LSTM on Empty, MultiRoom and DoorKey, 10 seeds.
algorithms: [SOC, OC, A2C, A2C-RIM, SAC, PPO]
environments:
  - name: MiniGrid-Empty-Random-6x6-v0
    preset: minigrid-empty
  - name: MiniGrid-MultiRoom-N2-S4-v0
    preset: minigrid-multiroom
  - name: MiniGrid-DoorKey-6x6-v0
    preset: minigrid-doorkey
seeds: 10
budget_env_steps: 500000
evaluation:
  interval_env_steps: 10000
  episodes: 20
checkpoint:
  every_evaluations: 5
smoke:
  budget_env_steps: 2000
  evaluation: {interval_env_steps: 1000, episodes: 2}
