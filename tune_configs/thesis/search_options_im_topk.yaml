# Hyperparameter search over the number of options, of independent mechanisms (IMs) and top-k,
# on DoorKey-6x6. Every grid point is valid (top_k <= num_mechanisms); ASHA stops the
# weakest trials early on their evaluation return.
name: search_options_im_topk
description: SOC on DoorKey-6x6 over options x IMs x top-k, 3 seeds, ASHA early stopping.
algorithms: [SOC]
environments:
  - name: MiniGrid-DoorKey-6x6-v0
    preset: minigrid-doorkey
seeds: 3
grid:
  num_options: [2, 3, 4]
  num_mechanisms: [4, 6]
  top_k: [2, 3, 4]
search:
  num_samples: 1
  space:
    lr: {loguniform: [0.0002, 0.001]}
  scheduler:
    type: asha
    grace_period_env_steps: 50000
    reduction_factor: 3
budget_env_steps: 300000
evaluation:
  interval_env_steps: 10000
  episodes: 20
checkpoint:
  every_evaluations: 5
