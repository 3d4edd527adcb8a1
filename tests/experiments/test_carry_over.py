"""``carry_from``: a new run keeps an earlier run's complete trials and runs only the others."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from ray.tune.search.variant_generator import generate_variants
from tiny_experiment import tiny_experiment

from soc_rllib.experiments import SpecError, load_spec, run_experiment
from soc_rllib.experiments import result_keys as keys
from soc_rllib.experiments.report import load_experiment
from soc_rllib.experiments.runner import CARRIED_DIR, TUNER_STATE_FILE, _grid_without, write_spec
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
    with pytest.raises(SpecError, match="a search samples its trials"):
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
