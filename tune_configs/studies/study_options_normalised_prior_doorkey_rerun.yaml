# Options study (benchmarks/results/options_study.md): section 15's confirmation rerun on code that follows its seeds (c79554d and after) and evaluates each
# env's first episodes (ed52a7a and after). Section 15 ran this row on older code, where replay draws and weight
# syncs followed timing; section 19 found that a conclusion of those runs (seed 100 does not divide) did not
# carry over to this code. Row, seeds, budget and evaluation as section 15's file; the rule is the study's bar,
# fixed in options_study.md section 20 before any run.
name: study_options_normalised_prior_doorkey_rerun
description: SOC on MiniGrid-DoorKey-6x6, learned xi for 4-step options, the Bernoulli(1/4) prior on beta at weight 1 with the termination advantage normalised by its batch spread, seeds 0-4, 500k env steps, on code that follows its seeds.
algorithms:
  - name: SOC
    label: "SOC duration 4 prior 1 normalised"
    training: {target_option_duration: 4, termination_prior_weight: 1.0, normalize_termination_advantage: true}
environments:
  - {name: MiniGrid-DoorKey-6x6-v0, label: DoorKey-6x6, preset: minigrid-doorkey}
seeds: [0, 1, 2, 3, 4]
budget_env_steps: 500000
evaluation: {interval_env_steps: 10000, episodes: 20, explore: true}
resources: {num_env_runners: 0, max_concurrent_trials: 2}
checkpoint: {every_evaluations: 5, num_to_keep: 1}
