# four_rooms_transfer.md: the option-critic paper's first experiment (Bacon, Harb and Precup, AAAI 2017,
# section 5): Four Rooms with the goal in the east hallway, moved after 1,000 training episodes to a cell of the
# south-east room ([9, 10], drawn once with numpy's default_rng(2017) among that room's 20 cells before any run,
# the same for every trial). SOC and OC with 4 and 8 options against the flat A2C (LSTM) and PPO (LSTM), the
# library's defaults (no preset: the thesis has none for this domain). Rule fixed before any run, in the study.
name: study_four_rooms_transfer
description: SOC and OC with 4 and 8 options, A2C and PPO-LSTM on FourRooms-v0, the goal moved from the east hallway to [9, 10] after 1,000 training episodes, 5 seeds, 200k env steps.
algorithms:
  - {name: SOC, label: "SOC 4 options", training: {num_options: 4}}
  - {name: SOC, label: "SOC 8 options", training: {num_options: 8}}
  - {name: OC, label: "OC 4 options", training: {num_options: 4}}
  - {name: OC, label: "OC 8 options", training: {num_options: 8}}
  - A2C
  - PPO
environments:
  - name: FourRooms-v0
    label: four-rooms
    schedule:
      - {after_episodes: 1000, env_config: {goal: [9, 10]}}
seeds: [0, 1, 2, 3, 4]
budget_env_steps: 200000
evaluation: {interval_env_steps: 5000, episodes: 10, explore: true}
resources: {num_env_runners: 0, max_concurrent_trials: 2}
checkpoint: {every_evaluations: 4, num_to_keep: 1}
