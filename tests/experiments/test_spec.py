"""Experiment files: every kind of bad input fails before Ray starts, naming the key; the thesis files pass."""

from __future__ import annotations

import copy
import re
import sys
from pathlib import Path

import pytest

from soc_rllib.experiments import SpecError, load_spec, parse_spec
from soc_rllib.experiments.trial_config import build_algorithm_config

TUNE_CONFIGS = Path(__file__).parents[2] / "tune_configs"
THESIS_FILES = sorted(TUNE_CONFIGS.rglob("*.yaml"))

VALID = {
    "name": "tiny",
    "algorithms": ["SOC", {"name": "OC", "label": "OC-small", "training": {"num_options": 2}}],
    "environments": ["MiniGrid-Empty-5x5-v0", {"name": "MovingBandits-v0", "env_config": {"num_goals": 5}}],
    "seeds": [0, 1],
    "budget_env_steps": 2000,
    "evaluation": {"interval_env_steps": 500, "episodes": 3},
}


LR_SPACE = {"lr": {"loguniform": [1e-4, 1e-3]}}


def with_changes(**changes):
    document = copy.deepcopy(VALID)
    document.update(changes)
    return document


def test_a_valid_file_expands_into_the_product_of_its_axes():
    spec = parse_spec(with_changes(grid={"top_k": [2, 3]}))
    assert spec.num_trials == 2 * 2 * 2 * 2
    assert spec.total_env_steps == 16 * 2000
    labels = {(trial.algorithm, trial.environment) for trial in spec.trials}
    assert ("OC-small top_k=2", "MovingBandits-v0 num_goals=5") in labels
    trial = next(t for t in spec.trials if t.algorithm == "OC-small top_k=3" and t.seed == 1)
    assert trial.training == {"num_options": 2, "top_k": 3}
    assert trial.hyperparameters == {"top_k": 3}
    assert len({trial.trial_key for trial in spec.trials}) == spec.num_trials


def test_trial_configs_carry_the_overrides_seed_and_evaluation():
    spec = parse_spec(with_changes(training={"lr": 0.002}, resources={"num_env_runners": 0}))
    trial = next(t for t in spec.trials if t.algorithm == "OC-small" and t.env == "MovingBandits-v0")
    config = build_algorithm_config(trial, resources=spec.resources, eval_episodes=spec.eval_episodes)
    assert (config.num_options, config.lr, config.seed, config.num_env_runners) == (2, 0.002, trial.seed, 0)
    assert config.env_config == {"num_goals": 5}
    assert config.evaluation_duration == 3 and config.evaluation_duration_unit == "episodes"
    assert not config.state_abstraction
    assert spec.eval_explore and config.evaluation_config["explore"] is True  # the default: sampled, as in training


def test_checkpoint_replay_buffer_switches_the_off_policy_algorithms_buffers_in_checkpoints():
    default = parse_spec(with_changes())
    assert default.checkpoint_replay_buffer is None
    soc = next(t for t in default.trials if t.algorithm_name == "SOC")
    config = build_algorithm_config(soc, resources=default.resources, eval_episodes=1)
    assert config.store_buffer_in_checkpoints is True  # SOCConfig's own default: one source of truth
    spec = parse_spec(with_changes(checkpoint={"replay_buffer": False}))
    for trial in spec.trials:
        config = build_algorithm_config(
            trial, resources=spec.resources, eval_episodes=1, checkpoint_replay_buffer=spec.checkpoint_replay_buffer
        )
        assert config.store_buffer_in_checkpoints is False, trial.algorithm


def test_evaluation_explore_false_makes_the_evaluation_greedy():
    spec = parse_spec(with_changes(evaluation={"interval_env_steps": 500, "episodes": 3, "explore": False}))
    trial = spec.trials[0]
    config = build_algorithm_config(
        trial, resources=spec.resources, eval_episodes=spec.eval_episodes, eval_explore=spec.eval_explore
    )
    assert config.evaluation_config["explore"] is False
    assert config.get_evaluation_config_object().explore is False


def test_evaluation_stop_at_return_is_read_and_absent_by_default():
    assert parse_spec(VALID).eval_stop_at_return is None
    spec = parse_spec(with_changes(evaluation={"interval_env_steps": 500, "stop_at_return": 1}))
    assert spec.eval_stop_at_return == 1.0


def test_a_preset_sets_the_domain_hyperparameters():
    document = with_changes(environments=[{"name": "MiniGrid-DoorKey-6x6-v0", "preset": "reacher"}])
    trial = parse_spec(document).trials[0]
    config = build_algorithm_config(trial, resources={}, eval_episodes=1)
    assert (config.env, config.num_mechanisms, config.top_k, config.value_size) == ("MiniGrid-DoorKey-6x6-v0", 6, 4, 64)


@pytest.mark.parametrize(
    "changes, expected",
    [
        ({"algorithms": ["SOC", "DQN"]}, ["algorithms[1].name", "'DQN'", "A2C-RIM"]),
        ({"environments": ["MiniGrid-Nowhere-v0"]}, ["environments[0]", "MiniGrid-Nowhere-v0"]),
        ({"budget": 10}, ["unknown key 'budget'", "budget_env_steps"]),
        ({"evaluation": {"every": 5}}, ["evaluation", "'every'", "interval_env_steps"]),
        ({"evaluation": {"explore": "yes"}}, ["evaluation.explore", "true", "greedy"]),
        ({"evaluation": {"stop_at_return": "0.8"}}, ["evaluation.stop_at_return", "finite number", "'0.8'"]),
        ({"evaluation": {"stop_at_return": float("nan")}}, ["evaluation.stop_at_return", "finite number"]),
        ({"budget_env_steps": "lots"}, ["budget_env_steps", "integer"]),
        ({"seeds": []}, ["seeds", "non-empty list"]),
        ({"seeds": [0, 0]}, ["seeds", "twice"]),
        ({"grid": {"top_k": []}}, ["grid.top_k", "non-empty list"]),
        ({"grid": {"num_opts": [2]}}, ["grid.num_opts", "num_options"]),
        ({"training": {"top_k": 9}}, ["top_k", "num_mechanisms=4"]),
        ({"algorithms": [{"name": "SOC", "training": {"sharing": ["Nope"]}}]}, ["sharing", "'Nope'", "JointP"]),
        ({"algorithms": [{"name": "A2C", "training": {"num_options": 2}}]}, ["algorithms[0].training.num_options"]),
        ({"environments": [{"name": "MovingBandits-v0", "env_config": {"goals": 2}}]}, ["environments[0]", "goals"]),
        ({"environments": [{"name": "MovingBandits-v0", "preset": "bandits"}]}, ["preset", "'bandits'", "reacher"]),
        ({"algorithms": "SOC"}, ["algorithms", "non-empty list"]),
        ({"algorithms": ["SOC", "SOC"]}, ["algorithms", "'SOC' appears twice"]),
        ({"name": "my experiment"}, ["name", "directory-safe"]),
        ({"search": {"space": {"lr": {"normal": [0, 1]}}}}, ["search.space.lr", "loguniform"]),
        ({"search": {"space": {"lr": {"uniform": [0.1, 0.01]}}}}, ["search.space.lr.uniform", "low < high"]),
        ({"search": {"space": {"top_k": {"choice": [2, 5]}}}}, ["search values {'top_k': 5}", "top_k"]),
        ({"search": {"space": {"lr": {"uniform": [0.1, 0.2]}}, "scheduler": {"type": "pbt"}}}, ["scheduler.type"]),
        ({"search": {"algorithm": "hyperopt", "space": LR_SPACE}}, ["search.algorithm", "'hyperopt'", "optuna"]),
        ({"search": {"objective": "return", "space": LR_SPACE}}, ["search.objective", "'return'", "auc_to_date"]),
        ({"search": {"algorithm": "optuna", "space": LR_SPACE}}, ["search.algorithm: optuna", "2 algorithms"]),
        (
            {"algorithms": ["SOC"], "environments": ["MiniGrid-Empty-5x5-v0"], "grid": {"top_k": [2, 3]}}
            | {"search": {"algorithm": "optuna", "space": LR_SPACE}},
            ["search.algorithm: optuna", "(top_k)", "search.space"],
        ),
        ({"report": {"auc_versus": "num_rooms"}}, ["report.auc_versus", "num_rooms"]),
        ({"resources": {"num_gpus": 1}}, ["resources", "'num_gpus'"]),
        ({"checkpoint": {"replay_buffer": "no"}}, ["checkpoint.replay_buffer", "true", "false"]),
    ],
)
def test_bad_input_names_the_key_and_what_is_allowed(changes, expected):
    with pytest.raises(SpecError) as error:
        parse_spec(with_changes(**changes), source="bad.yaml")
    message = str(error.value)
    assert message.startswith("bad.yaml: ")
    for part in expected:
        assert part in message


def optuna_search_file(**search):
    return with_changes(
        algorithms=["SOC"],
        environments=["MiniGrid-Empty-5x5-v0"],
        search={"algorithm": "optuna", "objective": "auc_to_date", "num_samples": 3, "space": LR_SPACE, **search},
    )


def test_an_optuna_search_trains_each_point_on_every_seed_and_maximises_its_objective():
    spec = parse_spec(optuna_search_file())
    assert (spec.search.algorithm, spec.search.objective) == ("optuna", "auc_to_date")
    assert spec.num_trials == 3 * 2  # three sampled points, each on seeds 0 and 1
    assert parse_spec(with_changes(search={"space": LR_SPACE})).search.algorithm == "random"  # the default
    assert parse_spec(with_changes(search={"space": LR_SPACE})).search.objective == "eval_return"


OPTIONS_SPACE = LR_SPACE | {"num_options": {"choice": [2, 3]}}


@pytest.mark.parametrize(
    ("search", "expected"),
    [
        ({"start_points": [{"lr": 5e-4, "tau": 0.1}]}, ["start_points[0].tau", "not a key of search.space"]),
        ({"start_points": [{"lr": 0.01}]}, ["start_points[0].lr", "[0.0001, 0.001]", "0.01"]),
        ({"start_points": [{"num_options": 4}]}, ["start_points[0].num_options", "choices [2, 3]"]),
        ({"start_points": [{"lr": 5e-4}] * 4}, ["4 start_points exceed num_samples=3"]),
        ({"start_points": {"lr": 5e-4}}, ["search.start_points", "must be a list"]),
        ({"algorithm": "random", "start_points": [{"lr": 5e-4}]}, ["start_points needs algorithm: optuna"]),
    ],
)
def test_start_points_outside_the_space_are_refused(search, expected):
    with pytest.raises(SpecError) as error:
        parse_spec(optuna_search_file(space=OPTIONS_SPACE, **search), source="bad.yaml")
    message = str(error.value)
    assert message.startswith("bad.yaml: search")
    for part in expected:
        assert part in message


def test_start_points_are_kept_in_the_spec_and_validated_as_configs():
    spec = parse_spec(
        optuna_search_file(space=OPTIONS_SPACE, start_points=[{"lr": 5e-4, "num_options": 3}, {"lr": 1e-4}])
    )
    assert spec.search.start_points == [{"lr": 5e-4, "num_options": 3}, {"lr": 1e-4}]
    assert spec.num_trials == 3 * 2, "start points are samples of the search, not extra ones"
    from soc_rllib.experiments.planning import plan

    assert "Optuna's TPE, 3 points, " in plan(spec) and "2 of them the file's start_points, trained first" in plan(spec)


def test_an_optuna_search_without_optuna_installed_says_what_to_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "optuna", None)  # import optuna raises ImportError
    with pytest.raises(SpecError, match=re.escape("pip install 'soc-rllib[search]'")):
        parse_spec(optuna_search_file(), source="bad.yaml")


def test_a_missing_required_key_is_named():
    document = with_changes()
    del document["seeds"]
    with pytest.raises(SpecError, match="missing required key 'seeds'"):
        parse_spec(document)


def test_malformed_yaml_and_missing_files_name_the_file(tmp_path):
    path = tmp_path / "broken.yaml"
    path.write_text("name: x\nalgorithms: [SOC\n")
    with pytest.raises(SpecError, match="broken.yaml: not valid YAML"):
        load_spec(path)
    with pytest.raises(SpecError, match="no such experiment file"):
        load_spec(tmp_path / "absent.yaml")
    path.write_text("- just\n- a list\n")
    with pytest.raises(SpecError, match="the file: must be a mapping"):
        load_spec(path)


def test_smoke_keeps_one_seed_and_shrinks_the_budget():
    spec = parse_spec(with_changes(seeds=10, budget_env_steps=10**6), smoke=True)
    assert {trial.seed for trial in spec.trials} == {0}
    assert spec.budget_env_steps < 10**6
    own = parse_spec(with_changes(smoke={"budget_env_steps": 777, "seeds": [3]}), smoke=True)
    assert own.budget_env_steps == 777 and {trial.seed for trial in own.trials} == {3}


EXPECTED_TRIALS = {
    "smoke.yaml": 2 * 1 * 2,
    "minigrid_table.yaml": 6 * 3 * 10,
    "moving_bandits.yaml": 2 * 3 * 10,
    "reacher.yaml": 2 * 1 * 10,
    "ablation_sharing.yaml": 7 * 1 * 10,
    "search_options_im_topk.yaml": 3 * 2 * 3 * 3,
    "search_doorkey_soc.yaml": 24 * 2,
    "search_doorkey_oc.yaml": 24 * 2,
    "search_doorkey_soc_near.yaml": 24 * 2,
    "levers_doorkey.yaml": 4 * 2,
    "search_doorkey_oc_near.yaml": 24 * 2,
    "study_doorkey_screen.yaml": 6 * 1 * 3,
    "study_schedule_screen.yaml": 3 * 1 * 3,
    "study_termination_screen.yaml": 4 * 1 * 3,
    "study_doorkey.yaml": 1 * 1 * 3,
    "study_doorkey_oc.yaml": 1 * 1 * 3,
    "study_moving_bandits.yaml": 2 * 2 * 3,
    "study_multiroom.yaml": 1 * 1 * 3,
    "study_empty.yaml": 1 * 1 * 3,
    "time_to_solve.yaml": 3 * 1 * 3,
    "reproduction_empty.yaml": 5 * 1 * 3,
    "reproduction_multiroom.yaml": 5 * 1 * 3,
    "reproduction_doorkey.yaml": 5 * 1 * 3,
    "reproduction_moving_bandits.yaml": 2 * 3 * 3,
    "reproduction_mb_authors_2goals.yaml": 2 * 1 * 5,
    "reproduction_mb_authors_5goals.yaml": 3 * 1 * 5,
    "reproduction_mb_authors_25goals.yaml": 3 * 1 * 5,
    "reproduction_reacher.yaml": 2 * 1 * 3,
    "reproduction_ablation_sharing.yaml": 7 * 1 * 3,
    "study_mb_variant.yaml": 2 * 3 * 2,
    "study_mb_screen.yaml": 5 * 1 * 2,
    "study_mb_screen_capacity.yaml": 3 * 1 * 2,
    "fault_injection.yaml": 2 * 1 * 3,
    "cartpole.yaml": 3 * 1 * 3,
    "study_options_screen.yaml": 6 * 1 * 3,
    "study_options_doorkey.yaml": 2 * 1 * 5,
    "study_options_division.yaml": 4 * 1 * 3,
    "study_options_centred.yaml": 4 * 1 * 3,
    "study_options_prior.yaml": 4 * 1 * 3,
    "study_options_normalised_prior.yaml": 4 * 3,
    "study_options_normalised_prior_doorkey.yaml": 5,
    "study_options_softmax.yaml": 4 * 3,
    "study_options_interest.yaml": 4 * 3,
    "study_options_normalised_centred.yaml": 2 * 3,
    "study_division_init.yaml": 4 * 4,
    "study_mechanism_selection.yaml": 3 * 4,
    "study_selection_ablation.yaml": 5 * 4,
    "study_selection_ablation_doorkey.yaml": 2 * 3,
    "study_split_inputs.yaml": 3 * 4,
    "study_input_tokens.yaml": 2 * 4,
    "study_inputs_mb25.yaml": 7 * 3,
    "study_four_rooms_transfer.yaml": 6 * 5,
    "study_reward_scale.yaml": 5 * 3 * 3,
    "study_pendulum.yaml": 6 * 1 * 3,
    "study_reward_scale_temperature.yaml": 4 * 3 * 3,
    "study_update_batch.yaml": 3 * 4,
    "study_reward_normalization.yaml": 2 * 3 * 3,
    "study_fused_lstm.yaml": 2 * 4,
    "time_to_solve_batch.yaml": 3 * 5,
    "study_every_option_learning.yaml": 3 * 4,
    "study_options_normalised_prior_doorkey_rerun.yaml": 5,
    "study_options_prior_doorkey.yaml": 1 * 1 * 5,
    "study_options_prior_centred.yaml": 4 * 1 * 3,
    "study_options_doorkey_defaults.yaml": 1 * 1 * 3,
    "study_options_prior_centred_doorkey.yaml": 1 * 1 * 5,
    "study_options_prior_centred_small.yaml": 2 * 1 * 3,
    "study_options_prior_centred_small_doorkey.yaml": 1 * 1 * 5,
}


def test_every_thesis_file_is_listed_here():
    assert sorted(path.name for path in THESIS_FILES) == sorted(EXPECTED_TRIALS)


def test_experiment_files_are_grouped_by_purpose_with_the_smoke_run_on_top():
    folders = {path.relative_to(TUNE_CONFIGS).parent.as_posix() for path in THESIS_FILES}
    assert folders == {".", "thesis", "reproduction", "studies", "planned"}
    assert [path.name for path in THESIS_FILES if path.parent == TUNE_CONFIGS] == ["smoke.yaml"]


@pytest.mark.parametrize("path", THESIS_FILES, ids=lambda path: path.name)
def test_every_thesis_file_passes_validation(path):
    spec = load_spec(path)
    assert spec.num_trials == EXPECTED_TRIALS[path.name]
    assert load_spec(path, smoke=True).num_trials <= spec.num_trials


def test_dry_run_prints_trials_and_budget(capsys):
    from soc_rllib.cli import main

    assert main(["tune", str(TUNE_CONFIGS / "thesis" / "minigrid_table.yaml"), "--dry-run"]) == 0
    out = capsys.readouterr().out
    assert "trials: 180 (6 algorithms x 3 environments x 10 seeds)" in out
    assert "90,000,000 in total" in out


def test_the_cli_reports_a_bad_file_without_starting_ray(tmp_path, capsys):
    import ray

    from soc_rllib.cli import main

    path = tmp_path / "bad.yaml"
    path.write_text("name: bad\nalgorithms: [SOC]\nenvironments: [Nowhere-v0]\nseeds: 1\nbudget_env_steps: 10\n")
    was_running = ray.is_initialized()
    assert main(["tune", str(path)]) == 2
    assert "environments[0]" in capsys.readouterr().err
    assert ray.is_initialized() == was_running


@pytest.mark.parametrize(
    "file, message",
    [
        # SOC's validate() checks gamma and every other numeric setting before Ray starts.
        (
            "algorithms: [SOC]\nenvironments: [MiniGrid-Empty-5x5-v0]\ntraining: {gamma: 2.0}\n",
            r"algorithm 'SOC' on environment 'MiniGrid-Empty-5x5-v0': SOCConfig: gamma must be in \(0, 1\], got 2.0",
        ),
        (
            "algorithms: [OC]\nenvironments: [MiniGrid-Empty-5x5-v0]\ntraining: {grad_clip: -1}\n",
            r"OCConfig: grad_clip must be > 0, or None to switch clipping off, got -1",
        ),
        # The environment is built once with its env_config: its own refusal is reported with the key.
        (
            "algorithms: [SOC]\nenvironments: [{name: MovingBandits-v0, env_config: {num_goals: 0}}]\n",
            r"environments\[0\]\.env_config: MovingBandits-v0 refuses it: num_goals must be an integer >= 2 .*, got 0",
        ),
    ],
)
def test_dry_run_refuses_bad_numbers_and_env_configs_before_ray(tmp_path, capsys, file, message):
    import ray

    from soc_rllib.cli import main

    path = tmp_path / "bad.yaml"
    path.write_text(f"name: bad\nseeds: 1\nbudget_env_steps: 1000\n{file}")
    was_running = ray.is_initialized()
    assert main(["tune", str(path), "--dry-run"]) == 2
    err = capsys.readouterr().err.strip()
    assert re.fullmatch(rf"soc-rllib tune: error: {re.escape(str(path))}: .*{message}", err), err
    assert len(err.splitlines()) == 1
    assert ray.is_initialized() == was_running
