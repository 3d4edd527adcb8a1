# Thesis Fig. 5-9: which parts of SOC's option-attention core should be shared between options.
# JointP: one W^P row for all options; SepV: a W^V per option; SepComm: communication per option.
name: ablation_sharing
description: SOC and its sharing ablations on DoorKey-6x6, 10 seeds.
algorithms:
  - SOC
  - {name: SOC, label: JointP, training: {sharing: [JointP]}}
  - {name: SOC, label: SepV, training: {sharing: [SepV]}}
  - {name: SOC, label: SepComm, training: {sharing: [SepComm]}}
  - {name: SOC, label: JointP+SepV, training: {sharing: [JointP, SepV]}}
  - {name: SOC, label: SepV+SepComm, training: {sharing: [SepV, SepComm]}}
  - {name: SOC, label: JointP+SepV+SepComm, training: {sharing: [JointP, SepV, SepComm]}}
environments:
  - name: MiniGrid-DoorKey-6x6-v0
    preset: minigrid-doorkey
seeds: 10
budget_env_steps: 500000
evaluation:
  interval_env_steps: 10000
  episodes: 20
checkpoint:
  every_evaluations: 5
