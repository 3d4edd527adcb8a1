# Options study (benchmarks/results/options_study.md): does SOC's initialisation decide whether its options divide DoorKey? options_study.md section 18 found
# that on the screens, within each row, which seeds divide depends on the seed (seed 100 under 3 of 15 rows). A
# seed fixes the environments (layouts, resets, sampling, replay) and the networks' first weights together;
# init_seed separates them. Rows: section 14's SOC row (the one section 15 confirmed on every part of the bar but
# division) with its weights drawn from init_seed 100, 101, 102 or 103; seeds 100-103 fix everything else. Sixteen
# runs, a 4 x 4 table. Design and reading (options_study.md section 19) fixed before any run.
name: study_division_init
description: SOC on MiniGrid-DoorKey-5x5 with section 14's row (learned xi for 4-step options, prior weight 1 on the normalised advantage), initial weights from init_seed 100-103 crossed with run seeds 100-103, 100k env steps.
algorithms:
  - name: SOC
    label: "SOC init 100"
    training: {target_option_duration: 4, termination_prior_weight: 1.0, normalize_termination_advantage: true, init_seed: 100}
  - name: SOC
    label: "SOC init 101"
    training: {target_option_duration: 4, termination_prior_weight: 1.0, normalize_termination_advantage: true, init_seed: 101}
  - name: SOC
    label: "SOC init 102"
    training: {target_option_duration: 4, termination_prior_weight: 1.0, normalize_termination_advantage: true, init_seed: 102}
  - name: SOC
    label: "SOC init 103"
    training: {target_option_duration: 4, termination_prior_weight: 1.0, normalize_termination_advantage: true, init_seed: 103}
environments:
  - {name: MiniGrid-DoorKey-5x5-v0, label: DoorKey-5x5, preset: minigrid-doorkey}
seeds: [100, 101, 102, 103]
budget_env_steps: 100000
evaluation: {interval_env_steps: 10000, episodes: 20, explore: true}
resources: {num_env_runners: 0, max_concurrent_trials: 2}
checkpoint: {every_evaluations: 5, num_to_keep: 1}
