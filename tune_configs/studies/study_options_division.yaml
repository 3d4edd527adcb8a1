# Options study (benchmarks/results/options_study.md), second screen: the learned margin for 4-step options (the first screen's confirmation row) kept, and one
# change a row on how the policy over options picks: a diversity reward (a discriminator q(omega | s); each step's
# reward gains 0.01 (log q(omega_t | s_t) - log p(omega_t)), at most 0.011 a step with 3 options, a few percent of
# DoorKey's goal reward over a solved episode), or the authors' Boltzmann policy over options (cradol's
# Categorical(logits=min Q_psi), temperature 1). SOC and OC with the same change. The baseline rows (SOC and OC
# duration 4, the same seeds, budget and evaluation) are study_options_screen's. Rows fixed before any run.
name: study_options_division
description: SOC and OC on MiniGrid-DoorKey-5x5, learned xi for 4-step options with a diversity reward or a Boltzmann policy over options, 3 screen seeds, 100k env steps.
algorithms:
  - {name: SOC, label: "SOC duration 4 diversity 0.01", training: {target_option_duration: 4, option_diversity: 0.01}}
  - {name: SOC, label: "SOC duration 4 Boltzmann", training: {target_option_duration: 4, option_selection: boltzmann, option_temperature: 1.0}}
  - {name: OC, label: "OC duration 4 diversity 0.01", training: {target_option_duration: 4, option_diversity: 0.01}}
  - {name: OC, label: "OC duration 4 Boltzmann", training: {target_option_duration: 4, option_selection: boltzmann, option_temperature: 1.0}}
environments:
  - {name: MiniGrid-DoorKey-5x5-v0, label: DoorKey-5x5, preset: minigrid-doorkey}
seeds: [100, 101, 102]
budget_env_steps: 100000
evaluation: {interval_env_steps: 10000, episodes: 20, explore: true}
resources: {num_env_runners: 0, max_concurrent_trials: 2}
checkpoint: {every_evaluations: 5, num_to_keep: 1}
