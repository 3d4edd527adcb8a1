"""``carry_from``: a new run keeps an earlier run's complete trials and runs only the others."""

from __future__ import annotations

import json
import pickle
import re
from pathlib import Path

import pytest
from ray.tune.search.variant_generator import generate_variants
from tiny_experiment import collected_search, search_plan, tiny_experiment

from soc_rllib import OCConfig
from soc_rllib.algorithms import presets
from soc_rllib.experiments import SpecError, load_spec, run_experiment
from soc_rllib.experiments import result_keys as keys
from soc_rllib.experiments.report import load_experiment
from soc_rllib.experiments.runner import CARRIED_DIR, TUNER_STATE_FILE, _grid_without, carry_over, write_spec
from soc_rllib.experiments.trials import trial_key_of

BUDGET = 2000
PLAN = tiny_experiment("carried", budget=BUDGET)


def earlier_run(tmp_path: Path, plan: str, reached: dict[int, int]) -> tuple[Path, Path]:
    """The plan's file and an earlier run's collected copy: seed -> the env steps its trial reached."""
    spec_path = tmp_path / "carried.yaml"
    spec_path.write_text(plan)
    spec = load_spec(spec_path)
    earlier = tmp_path / "committed" / spec.name
    write_spec(spec, str(earlier))
    for seed, env_steps in reached.items():
        trial = tmp_path / "committed" / spec.name / "trials" / f"OC_seed{seed}_earlier"
        trial.mkdir(parents=True)
        params = {"algorithm": "OC", "environment": "MiniGrid-Empty-5x5-v0", "seed": seed}
        params["run"] = {"grid_keys": [], "seeds": [0, 1]}
        (trial / "params.json").write_text(json.dumps(params))
        lines = [{keys.ENV_STEPS: steps, keys.EVAL_RETURN: 0.5} for steps in range(1000, env_steps + 1, 1000)]
        (trial / "result.json").write_text("".join(json.dumps(line) + "\n" for line in lines))
    return spec_path, earlier


def test_the_grid_without_carried_trials_keeps_every_axis_a_key_of_its_own():
    axes = {"algorithm": ["OC", "SOC"], "environment": ["E"], "num_options": [2, 4], "seed": [0, 1]}
    run = {"grid_keys": ["num_options"], "seeds": [0, 1]}
    skip = frozenset({"OC num_options=2 | E | seed=1", "SOC num_options=4 | E | seed=0"})
    space = {**_grid_without(axes, skip, run), "run": run}
    configs = [config for _, config in generate_variants(space)]
    keys_run = sorted(trial_key_of(config) for config in configs)
    every = sorted(
        f"{algorithm} num_options={options} | E | seed={seed}"
        for algorithm in ("OC", "SOC")
        for options in (2, 4)
        for seed in (0, 1)
    )
    assert keys_run == sorted(set(every) - skip)
    assert all(isinstance(config["seed"], int) for config in configs)


def test_carried_trials_are_not_rerun_and_the_rest_run(ray_session, tmp_path):
    spec_path, earlier = earlier_run(tmp_path, PLAN, {0: BUDGET, 1: BUDGET // 2})  # seed 1 stopped short
    storage = tmp_path / "results"
    summary = run_experiment(spec_path, storage=storage, carry_from=earlier, verbose=0)

    assert summary.num_errors == 0
    experiment_dir = storage / "carried"
    carried = sorted(path.name for path in (experiment_dir / CARRIED_DIR).iterdir())
    assert carried == ["OC_seed0_earlier"], "only the complete trial carries over"
    ran = [json.loads(path.read_text()) for path in experiment_dir.glob("OC_*/params.json")]
    assert [params["seed"] for params in ran] == [1], "Tune ran the trial that was not complete, only it"
    experiment = load_experiment(experiment_dir)
    seeds = {run.seed: run for run in experiment.runs}
    assert sorted(seeds) == [0, 1] and not experiment.missing
    assert seeds[0].directory.parent.name == CARRIED_DIR
    assert all(run.last_env_steps >= BUDGET for run in experiment.runs)
    assert [len(group.complete) for group in summary.report.groups] == [2]


def test_an_experiment_carried_whole_needs_no_tune(tmp_path):
    spec_path, earlier = earlier_run(tmp_path, PLAN, {0: BUDGET, 1: BUDGET})
    summary = run_experiment(spec_path, storage=tmp_path / "results", carry_from=earlier, verbose=0)
    assert not (tmp_path / "results" / "carried" / TUNER_STATE_FILE).exists()
    assert [len(group.complete) for group in summary.report.groups] == [2]


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda plan: plan.replace("seeds: [0, 1]", "seeds: [0, 2]"), "planned other trials"),
        (lambda plan: plan.replace(f"budget_env_steps: {BUDGET}", "budget_env_steps: 4000"), "budget_env_steps"),
        (lambda plan: plan.replace("replay_ratio: 4", "replay_ratio: 8"), "planned other trials"),
    ],
)
def test_carry_from_refuses_another_plan(tmp_path, change, message):
    spec_path, earlier = earlier_run(tmp_path, PLAN, {0: BUDGET})
    spec_path.write_text(change(PLAN))
    with pytest.raises(SpecError, match=message):
        run_experiment(spec_path, storage=tmp_path / "results", carry_from=earlier)
    assert not (tmp_path / "results").exists(), "refused before anything was written"


def test_a_carried_trial_whose_preset_changed_is_refused_one_that_runs_again_is_not(tmp_path, monkeypatch):
    with_preset = "environments: [{name: MiniGrid-Empty-5x5-v0, preset: minigrid-empty}]"
    plan = PLAN.replace("environments: [MiniGrid-Empty-5x5-v0]", with_preset)
    spec_path, earlier = earlier_run(tmp_path, plan, {0: BUDGET, 1: BUDGET // 2})  # seed 1 runs again
    spec = load_spec(spec_path)
    stored = json.loads((earlier / "experiment_spec.json").read_text())
    seed_1 = next(trial.trial_key for trial in spec.trials if trial.seed == 1)
    stored["resolved_settings"][seed_1]["td_lambda"] = 0.5  # it ran with another value: no matter
    (earlier / "experiment_spec.json").write_text(json.dumps(stored))
    assert [run.seed for run in carry_over(spec, earlier).runs] == [0]

    changed = {"minigrid-empty": {"td_lambda": presets.Tuned(0.5, "a test's")}}
    monkeypatch.setattr(presets, "DOMAIN_TUNED", changed)
    # The value it ran with is the config class's default, which the stored plan holds since class_defaults.
    ran_with = re.escape(repr(OCConfig().td_lambda))
    with pytest.raises(SpecError, match=rf"seed=0: td_lambda {ran_with} -> 0\.5 \(its preset or the code changed\)"):
        carry_over(load_spec(spec_path), earlier)


def test_a_plan_stored_before_a_trial_field_existed_carries_over_while_the_field_is_left_empty(tmp_path):
    spec_path, earlier = earlier_run(tmp_path, PLAN, {0: BUDGET, 1: BUDGET})
    stored = json.loads((earlier / "experiment_spec.json").read_text())
    for trial in stored["trials"]:
        assert trial.pop("env_modules") == []
    del stored["resolved_settings"]  # nor stored its presets' values: not compared
    (earlier / "experiment_spec.json").write_text(json.dumps(stored))
    assert len(carry_over(load_spec(spec_path), earlier).runs) == 2
    with_modules = "environments: [{name: MiniGrid-Empty-5x5-v0, modules: [json]}]"
    spec_path.write_text(PLAN.replace("environments: [MiniGrid-Empty-5x5-v0]", with_modules))
    with pytest.raises(SpecError, match="planned other trials"):
        carry_over(load_spec(spec_path), earlier)


def test_carry_from_refuses_a_resume_a_search_and_a_directory_without_a_plan(tmp_path):
    spec_path, earlier = earlier_run(tmp_path, PLAN, {0: BUDGET})
    storage = tmp_path / "results"
    with pytest.raises(SpecError, match="no experiment_spec.json"):
        run_experiment(spec_path, storage=storage, carry_from=tmp_path)
    write_spec(load_spec(spec_path), str(storage / "carried"))
    (storage / "carried" / TUNER_STATE_FILE).write_bytes(b"")
    with pytest.raises(SpecError, match="carry_from is for a new run"):
        run_experiment(spec_path, storage=storage, resume=True, carry_from=earlier)
    search = PLAN + "search: {num_samples: 2, space: {lr: {loguniform: [0.0001, 0.001]}}}\n"
    spec_path.write_text(search.replace("name: carried", "name: searched"))
    with pytest.raises(SpecError, match="a random search samples its trials"):
        run_experiment(spec_path, storage=storage, carry_from=earlier)


def test_the_cli_passes_carry_from_and_reports_a_refusal(tmp_path, capsys):
    from soc_rllib.cli import main

    spec_path, earlier = earlier_run(tmp_path, PLAN.replace("seeds: [0, 1]", "seeds: [0]"), {0: BUDGET})
    storage = str(tmp_path / "results")
    assert main(["tune", str(spec_path), "--storage", storage, "--carry-from", str(tmp_path)]) == 2
    assert "no experiment_spec.json" in capsys.readouterr().err
    assert main(["tune", str(spec_path), "--storage", storage, "--carry-from", str(earlier), "--verbose", "0"]) == 0
    assert "1/1 planned trials complete" in capsys.readouterr().out
    assert (tmp_path / "results" / "carried" / CARRIED_DIR / "OC_seed0_earlier" / "result.json").is_file()


POINT_A, POINT_B, POINT_C = (
    {"lr": 0.0002, "num_options": 2},
    {"lr": 0.0005, "num_options": 3},
    {"lr": 0.0009, "num_options": 2},
)


def test_an_optuna_search_carries_the_points_that_ended_on_every_seed(tmp_path):
    spec_path, earlier = collected_search(
        tmp_path,
        samples=3,
        runs=[
            (POINT_A, 0, BUDGET, 0.4, False),  # at its budget
            (POINT_A, 1, BUDGET // 2, 0.1, True),  # stopped by ASHA: Tune marked its last result done
            (POINT_B, 0, BUDGET, 0.9, False),
            (POINT_B, 1, BUDGET // 2, 0.8, False),  # interrupted: the point did not end
            (POINT_C, 0, BUDGET, 0.7, False),  # its seed 1 never ran
        ],
    )
    spec_path.write_text(search_plan(4))  # a search carried on may sample more points
    carried = carry_over(load_spec(spec_path), earlier, resume=False)

    assert carried.points == [{"search/lr": 0.0002, "search/num_options": 2}]
    assert carried.objectives == pytest.approx([0.25]), "the mean over the seeds of each run's last AUC"
    assert sorted(run.seed for run in carried.runs) == [0, 1]
    assert carried.trials_left(load_spec(spec_path)) == 3 * 2, "three points left, each on both seeds"


def test_carrying_a_search_refuses_another_space_and_a_grid(tmp_path):
    spec_path, earlier = collected_search(tmp_path, samples=2, runs=[(POINT_A, 0, BUDGET, 0.4, False)])
    spec_path.write_text(search_plan(2, options="[2, 4]"))
    with pytest.raises(SpecError, match="first difference: search"):
        run_experiment(spec_path, storage=tmp_path / "results", carry_from=earlier)
    (tmp_path / "grid").mkdir()
    _, grid = earlier_run(tmp_path / "grid", PLAN.replace("name: carried", "name: searched"), {0: BUDGET})
    spec_path.write_text(search_plan(2))
    with pytest.raises(SpecError, match="was not a search"):
        run_experiment(spec_path, storage=tmp_path / "results", carry_from=grid)
    assert not (tmp_path / "results").exists(), "refused before anything was written"


def test_a_carried_search_samples_only_the_points_left_and_tpe_starts_from_thecarry_over(ray_session, tmp_path):
    spec_path, earlier = collected_search(
        tmp_path,
        samples=2,
        runs=[(point, seed, BUDGET, auc, False) for point, auc in ((POINT_A, 0.2), (POINT_B, 0.6)) for seed in (0, 1)],
    )
    spec_path.write_text(search_plan(3))
    storage = tmp_path / "results"
    summary = run_experiment(spec_path, storage=storage, carry_from=earlier, verbose=0)

    assert summary.num_errors == 0
    experiment_dir = storage / "searched"
    assert len(list((experiment_dir / CARRIED_DIR).iterdir())) == 4
    ran = [json.loads(path.read_text()) for path in experiment_dir.glob("OC_*/params.json")]
    assert sorted(params["__trial_index__"] for params in ran) == [0, 1], "one new point, on both seeds"
    assert len({json.dumps(params["search"], sort_keys=True) for params in ran}) == 1
    rows = [group for group in summary.report.groups if group.runs]
    assert len(rows) == 3 and all(len(group.complete) == 2 for group in rows)
    (state,) = experiment_dir.glob("searcher-state-*.pkl")
    study = pickle.loads(state.read_bytes())["_ot_study"]  # the Repeater saves its OptunaSearch's attributes
    values = [trial.value for trial in study.trials]
    assert len(values) == 3, "the two carried points and the new one"
    assert values[:2] == pytest.approx([0.2, 0.6]), "TPE's study starts with the carried points, already evaluated"


def test_tune_marks_the_last_result_of_a_trial_asha_stopped_done(ray_session, tmp_path):
    """What ``ended_runs`` reads to tell a trial ASHA stopped from one that was interrupted."""
    from ray import tune
    from ray.tune.schedulers import ASHAScheduler

    def _rising(config):  # local, so that the trial processes get it by value; the later trials rise slower
        for step in range(1, 6):
            tune.report({"env_steps": step * 1000, "auc_to_date": config["slope"] * step})

    scheduler = ASHAScheduler(time_attr=keys.ENV_STEPS, max_t=5000, grace_period=1000, reduction_factor=2)
    tuner = tune.Tuner(
        _rising,
        param_space={"slope": tune.grid_search([0.4, 0.3, 0.2, 0.1])},
        tune_config=tune.TuneConfig(metric=keys.AUC_TO_DATE, mode="max", scheduler=scheduler, max_concurrent_trials=1),
        run_config=tune.RunConfig(name="asha", storage_path=str(tmp_path), verbose=0),
    )
    tuner.fit()
    last = [json.loads(path.read_text().splitlines()[-1]) for path in (tmp_path / "asha").glob("*/result.json")]
    stopped = [line for line in last if line[keys.ENV_STEPS] < 5000]
    assert stopped, "ASHA stopped the weaker trials before the end"
    assert all(line["done"] is True for line in stopped)


def test_report_copy_to_keeps_what_a_search_carries_over(tmp_path, capsys):
    from soc_rllib.cli import main

    runs = [(POINT_A, seed, BUDGET, 0.3, False) for seed in (0, 1)] + [(POINT_B, 0, BUDGET // 2, 0.5, True)]
    spec_path, earlier = collected_search(tmp_path, samples=2, runs=runs)
    copy = tmp_path / "kept"
    assert main(["report", str(earlier), "--copy-to", str(copy)]) == 0
    assert f"copied to {copy}" in capsys.readouterr().out
    assert not list(copy.rglob("checkpoint_*"))
    from_copy, from_original = (
        carry_over(load_spec(spec_path), copy, False),
        carry_over(load_spec(spec_path), earlier, False),
    )
    assert from_copy.points == from_original.points == [{"search/lr": 0.0002, "search/num_options": 2}]
    assert main(["report", "s3://bucket/searched", "--copy-to", str(copy)]) == 2
    assert "copies a local experiment directory" in capsys.readouterr().err


def test_a_continued_search_does_not_draw_its_start_s_points_again(tmp_path):
    from soc_rllib.experiments.runner import Carried

    spec_path, _ = collected_search(tmp_path, samples=3, runs=[])
    spec = load_spec(spec_path)
    start = first_suggestions(spec, Carried(), 2)
    assert first_suggestions(spec, Carried(), 2) == start, "a fresh search is reproducible"
    assert start[0] != start[1]
    continued = Carried(points=[{f"search/{key}": value for key, value in start[0].items()}], objectives=[0.5])
    assert not set(map(json.dumps, first_suggestions(spec, continued, 2))) & set(map(json.dumps, start))


def test_a_dry_run_says_what_would_carry_over_and_starts_nothing(tmp_path, capsys):
    from soc_rllib.cli import main

    runs = [(POINT_A, seed, BUDGET, 0.3, False) for seed in (0, 1)]
    spec_path, earlier = collected_search(tmp_path, samples=3, runs=runs)
    assert main(["tune", str(spec_path), "--dry-run", "--carry-from", str(earlier)]) == 0
    out = capsys.readouterr().out
    assert "1 ended point(s) on every seed (2 trials), not rerun; TPE starts from them and samples 2 more" in out
    assert not (tmp_path / "results").exists()
    spec_path.write_text(search_plan(3, options="[2, 4]"))
    assert main(["tune", str(spec_path), "--dry-run", "--carry-from", str(earlier)]) == 2
    assert "first difference: search" in capsys.readouterr().err


START_POINTS = "  start_points: [{lr: 0.0005, num_options: 3}, {num_options: 2}]\n"


def first_suggestions(spec, carried, count: int) -> list[dict]:
    """The sampled settings of the search's first ``count`` points, as TPE hands them to Tune."""
    from soc_rllib.experiments.runner import _distribution, _optuna_search

    space = {"search": {key: _distribution(dist) for key, dist in spec.search.space.items()}}
    searcher = _optuna_search(spec, keys.AUC_TO_DATE, carried)
    searcher.set_search_properties(keys.AUC_TO_DATE, keys.BEST_MODE, space)
    suggested = [searcher.suggest(f"trial_{n}")["search"] for n in range(count * len(spec.seeds))]
    return suggested[:: len(spec.seeds)]  # the Repeater hands each point to every seed in turn


def test_start_points_are_trained_first_and_a_key_they_leave_out_is_sampled(tmp_path):
    from soc_rllib.experiments.runner import Carried

    spec_path = tmp_path / "started.yaml"
    spec_path.write_text(search_plan(3) + START_POINTS)
    first, second, third = first_suggestions(load_spec(spec_path), Carried(), 3)
    assert first == {"lr": 0.0005, "num_options": 3}
    assert second["num_options"] == 2 and 0.0001 <= second["lr"] <= 0.001
    assert third["lr"] != second["lr"], "the third point is TPE's own"


def test_a_carried_start_point_is_not_queued_again(tmp_path):
    spec_path, earlier = collected_search(tmp_path, samples=3, runs=[])
    spec_path.write_text(search_plan(3) + START_POINTS)
    spec = load_spec(spec_path)
    write_spec(spec, str(earlier))  # the earlier run had the start points too
    for seed in (0, 1):
        trial = earlier / "trials" / f"OC_seed{seed}_started"
        trial.mkdir(parents=True)
        params = {"algorithm": "OC", "environment": "MiniGrid-Empty-5x5-v0", "search": {"lr": 0.0005, "num_options": 3}}
        params |= {"run": {"grid_keys": [], "seeds": [0, 1]}, "__trial_index__": seed}
        (trial / "params.json").write_text(json.dumps(params))
        line = {keys.ENV_STEPS: BUDGET, keys.EVAL_RETURN: 0.5, keys.AUC_TO_DATE: 0.3}
        (trial / "result.json").write_text(json.dumps(line) + "\n")
    carried = carry_over(spec, earlier, resume=False)
    assert carried.start_points_left(spec) == [{"num_options": 2}]
    assert "1 of them the file's start points; the file's start points that ended already (1)" in carried.describe(spec)
    (first,) = first_suggestions(spec, carried, 1)
    assert first["num_options"] == 2, "the start point left comes first; the carried one is not rerun"


def test_a_search_stored_without_start_points_carries_to_one_without_them_only(tmp_path):
    spec_path, earlier = collected_search(tmp_path, samples=2, runs=[(POINT_A, 0, BUDGET, 0.4, False)])
    stored = json.loads((earlier / "experiment_spec.json").read_text())
    assert "start_points" not in stored["search"], "a search without them stores what it stored before they existed"
    assert carry_over(load_spec(spec_path), earlier, resume=False).points == []
    spec_path.write_text(search_plan(2) + START_POINTS.replace("}, {num_options: 2}", "}"))
    with pytest.raises(SpecError, match="first difference: search"):
        carry_over(load_spec(spec_path), earlier, resume=False)
