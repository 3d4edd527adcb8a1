# Time to solve DoorKey-6x6: env steps and wall-clock until the evaluation return first reaches 0.8.
# benchmarks/time_to_solve.py runs each (algorithm, seed) of this file as an experiment of its own,
# one after another, with each row's budget (SOC and OC 500k env steps, PPO-MiniGrid 300k), and
# writes benchmarks/results/time_to_solve.md. Each trial ends at its first evaluation return >= 0.8
# (the script's --target) or at its budget; run alone, this file gives every row 500k.
name: time_to_solve
description: SOC and OC with their defaults, PPO-LSTM with rl-starter-files' settings, DoorKey-6x6, 3 seeds.
algorithms: [SOC, OC, PPO-MiniGrid]
environments:
  - {name: MiniGrid-DoorKey-6x6-v0, label: DoorKey-6x6, preset: minigrid-doorkey}
seeds: [0, 1, 2]
budget_env_steps: 500000
evaluation: {interval_env_steps: 10000, episodes: 20, explore: true, stop_at_return: 0.8}
# Each algorithm's own EnvRunners (all three: one EnvRunner with 8 envs, 2 CPUs), one trial at a time.
resources: {max_concurrent_trials: 1}
# The seconds counted include checkpoints: one at the end of a run, without replay buffers. A failed
# trial is not retried from a checkpoint, which would hide the time it lost; the script reruns it.
checkpoint: {every_evaluations: 1000, num_to_keep: 1, replay_buffer: false}
max_failures: 0
