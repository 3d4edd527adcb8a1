# The experiment benchmarks/fault_injection.py runs twice on the two-node local cluster: once without
# faults, once while it kills EnvRunners, trial processes and the worker node at random times. One remote
# EnvRunner per trial, so that EnvRunner processes exist to kill; every evaluation is checkpointed (with
# the replay buffer) and a trial may fail up to 20 times.
name: fault_injection
description: OC and SOC on MiniGrid-Empty-5x5, 3 seeds each, 10k env steps, a checkpoint at every evaluation; the file of the fault-injection benchmark.
algorithms: [OC, SOC]
environments: [MiniGrid-Empty-5x5-v0]
seeds: [0, 1, 2]
budget_env_steps: 10000
evaluation: {interval_env_steps: 1000, episodes: 5}
training: {num_steps_sampled_before_learning_starts: 500}
resources: {num_env_runners: 1, num_envs_per_env_runner: 4, max_concurrent_trials: 2}
checkpoint: {every_evaluations: 1, num_to_keep: 2}
max_failures: 20
