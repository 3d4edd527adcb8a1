# Options study (benchmarks/results/options_study.md), eighth screen: pi_Omega's side. Section 15 found that no termination objective makes options divide
# DoorKey's sub-tasks on 3 of 5 seeds, and that beta does not fire where a sub-task ends: what division there is
# comes from pi_Omega re-selecting. Epsilon-greedy gives the argmax option 93% of every choice however small its
# lead (section 15's runs at 500k: Q_psi's best option leads the second by a median 0.003-0.013), so one option
# can own every sub-task on a lead of a thousandth. A Boltzmann pi_Omega shares choices in proportion to the
# lead. Rows one change apart from section 14's prior 1 normalised rows: option_selection boltzmann at the
# authors' temperature 1 (Categorical(logits=Q) in cradol's agent.get_option), then temperature 1 -> 0.005 (the
# median lead, so a typical lead gives e:1 odds). SOC and OC alike. Rows and rule (options_study.md section 16)
# fixed before any run.
name: study_options_softmax
description: SOC and OC on MiniGrid-DoorKey-5x5, section 14's learned xi for 4-step options with the prior at weight 1 on the normalised termination advantage, and a Boltzmann policy over options (temperature 1 or 0.005), 3 screen seeds, 100k env steps.
algorithms:
  - name: SOC
    label: "SOC prior 1 normalised boltzmann 1"
    training: {target_option_duration: 4, termination_prior_weight: 1.0, normalize_termination_advantage: true, option_selection: boltzmann, option_temperature: 1.0}
  - name: SOC
    label: "SOC prior 1 normalised boltzmann 0.005"
    training: {target_option_duration: 4, termination_prior_weight: 1.0, normalize_termination_advantage: true, option_selection: boltzmann, option_temperature: 0.005}
  - name: OC
    label: "OC prior 1 normalised boltzmann 1"
    training: {target_option_duration: 4, termination_prior_weight: 1.0, normalize_termination_advantage: true, option_selection: boltzmann, option_temperature: 1.0}
  - name: OC
    label: "OC prior 1 normalised boltzmann 0.005"
    training: {target_option_duration: 4, termination_prior_weight: 1.0, normalize_termination_advantage: true, option_selection: boltzmann, option_temperature: 0.005}
environments:
  - {name: MiniGrid-DoorKey-5x5-v0, label: DoorKey-5x5, preset: minigrid-doorkey}
seeds: [100, 101, 102]
budget_env_steps: 100000
evaluation: {interval_env_steps: 10000, episodes: 20, explore: true}
resources: {num_env_runners: 0, max_concurrent_trials: 2}
checkpoint: {every_evaluations: 5, num_to_keep: 1}
