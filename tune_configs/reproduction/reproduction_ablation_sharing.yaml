# Reproduction (benchmarks/results/reproduction/), thesis Fig. 5-9 at reduced scale: which parts of SOC's
# option-attention core options should share. JointP: one W^P row for all options; SepV: a W^V per option;
# SepComm: communication weights per option; the thesis's seven rows (thesis/ablation_sharing.yaml at full scale).
# Budget 250k, not the DoorKey table's 500k, to fit about 10 trial-hours: two at a time, the reproduction's SOC
# DoorKey trials trained at 150-205 env steps/s, so a trial takes about 25 min and the 21 about 10 h. SOC with
# this preset first reaches an evaluation of 0.8 at 125k-350k (the reproduction's DoorKey seeds) and at a median of
# 180k (time_to_solve_rerun), so at 250k it is still improving on some seeds, and the AUC to 250k measures how fast
# each row learns, where a sharing choice would show. Protocol as every reproduction file: 20 evaluations of 20 episodes, sampled.
# Rule, fixed before the run: a row differs from SOC where Welch's p < 0.05 on its AUC over the 3 seeds; the
# thesis's ranking holds where SepComm has the lowest mean AUC and JointP the second lowest.
name: reproduction_ablation_sharing
description: SOC and its six sharing ablations (thesis Fig. 5-9) on DoorKey-6x6, 3 seeds, 250k env steps.
algorithms:
  - SOC
  - {name: SOC, label: JointP, training: {sharing: [JointP]}}
  - {name: SOC, label: SepV, training: {sharing: [SepV]}}
  - {name: SOC, label: SepComm, training: {sharing: [SepComm]}}
  - {name: SOC, label: JointP+SepV, training: {sharing: [JointP, SepV]}}
  - {name: SOC, label: SepV+SepComm, training: {sharing: [SepV, SepComm]}}
  - {name: SOC, label: JointP+SepV+SepComm, training: {sharing: [JointP, SepV, SepComm]}}
environments:
  - {name: MiniGrid-DoorKey-6x6-v0, label: DoorKey-6x6, preset: minigrid-doorkey}
seeds: [0, 1, 2]
budget_env_steps: 250000
evaluation: {interval_env_steps: 12500, episodes: 20, explore: true}
resources: {num_env_runners: 0, max_concurrent_trials: 2}
checkpoint: {every_evaluations: 4, num_to_keep: 1}
