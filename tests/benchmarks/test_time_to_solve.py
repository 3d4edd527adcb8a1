"""benchmarks/time_to_solve.py: the first evaluation at the target, one run's experiment file, the table."""

from __future__ import annotations

import math

import pytest
import yaml

from benchmarks import time_to_solve
from soc_rllib.experiments import load_spec, parse_spec


def curve(*points):
    """(env steps, return, trial seconds, evaluation seconds) per evaluation."""
    return [
        {"env_steps": steps, "eval_return": value, "seconds": seconds, "evaluation_s": evaluation}
        for steps, value, seconds, evaluation in points
    ]


def test_the_first_evaluation_at_the_target_counts_every_evaluation_before_it():
    points = curve((10_000, 0.1, 30, 5), (20_000, math.nan, 60, 6), (30_000, 0.8, 90, 7), (40_000, 0.95, 120, 8))
    assert time_to_solve.first_reaching(points, 0.8) == {"env_steps": 30_000, "seconds": 90, "evaluation_s": 18}
    assert time_to_solve.first_reaching(points, 0.99) is None
    assert time_to_solve.first_reaching([], 0.8) is None


def test_a_run_ends_at_the_target_or_its_budget_and_a_stopped_one_has_not_ended():
    assert time_to_solve.ended(curve((10_000, 0.2, 30, 5), (20_000, 0.85, 60, 6)), 500_000, 0.8)
    assert time_to_solve.ended(curve((500_000, 0.2, 30, 5)), 500_000, 0.8), "the budget ends a run that never reached"
    assert not time_to_solve.ended(curve((10_000, 0.2, 30, 5)), 500_000, 0.8), "stopped on the way"
    assert not time_to_solve.ended([], 500_000, 0.8), "stopped before its first evaluation"


def test_a_run_file_is_the_protocol_cut_to_one_row_and_seed_and_it_validates():
    document = yaml.safe_load(time_to_solve.SPEC.read_text())
    run = time_to_solve.run_document(
        document, "PPO-MiniGrid", 2, 3000, env="MiniGrid-Empty-5x5-v0", eval_interval=1000, eval_episodes=5
    )
    spec = parse_spec(run)
    (trial,) = spec.trials
    assert (trial.algorithm, trial.seed, trial.env, trial.preset) == (
        "PPO-MiniGrid",
        2,
        "MiniGrid-Empty-5x5-v0",
        "minigrid-doorkey",
    )
    assert (spec.budget_env_steps, spec.eval_interval_env_steps, spec.eval_episodes, spec.eval_explore) == (
        3000,
        1000,
        5,
        True,
    )
    assert spec.name == "time_to_solve_PPO-MiniGrid_seed2"
    assert spec.eval_stop_at_return == 0.8  # the file's: a run ends at its first evaluation at the target
    assert parse_spec(time_to_solve.run_document(document, "SOC", 0, 3000, target=0.5)).eval_stop_at_return == 0.5
    # Without overrides, the file's protocol: 20 episodes every 10,000 env steps.
    spec = parse_spec(time_to_solve.run_document(document, "SOC", 0, 500_000))
    assert (spec.trials[0].env, spec.eval_interval_env_steps, spec.eval_episodes) == (
        "MiniGrid-DoorKey-6x6-v0",
        10_000,
        20,
    )
    assert list(time_to_solve.file_rows(document)) == list(load_spec(time_to_solve.SPEC).algorithm_labels)


def test_another_file_names_its_rows_by_label_and_each_row_takes_its_algorithms_budget():
    document = yaml.safe_load((time_to_solve.REPO / "tune_configs" / "studies" / "levers_doorkey.yaml").read_text())
    rows = time_to_solve.file_rows(document)
    assert rows["SOC replay 64"] == "SOC" and next(iter(rows)) == "SOC preset"
    spec = parse_spec(time_to_solve.run_document(document, "SOC replay 64", 3, 500_000, target=0.8))
    (trial,) = spec.trials
    assert (trial.algorithm_name, trial.seed, spec.budget_env_steps, spec.eval_stop_at_return) == (
        "SOC",
        3,
        500_000,
        0.8,
    )
    assert trial.training["replay_ratio"] == 64, "the row's own settings come with it"
    with pytest.raises(ValueError, match=r"no budget for \['A2C'\]"):
        time_to_solve.file_rows({"algorithms": ["SOC", {"name": "A2C", "label": "a"}]})


def run(row, seed, points, budget=500_000):
    return {
        "row": row,
        "seed": seed,
        "config": f"{row}Config.from_preset('minigrid-doorkey')",
        "settings": {"lr": 0.0005},
        "budget_env_steps": budget,
        "curve": curve(*points),
        "load_average": 2.0,
        "driver_seconds": 30.0,
        "machine": {"processor": "x86_64", "cpus": 2, "torch": "2.13.0", "ray": "2.61.0", "python": "3.11.7"},
    }


def test_the_table_gives_mean_and_std_over_the_seeds_that_reached_and_names_the_others():
    results = {
        "protocol": {
            "spec": "tune_configs/studies/time_to_solve.yaml",
            "env": "MiniGrid-DoorKey-6x6-v0",
            "target": 0.8,
            "eval_interval_env_steps": 10_000,
            "eval_episodes": 20,
            "eval_explore": True,
            "budget_scale": 1.0,
        },
        "runs": [
            run("SOC", 0, [(10_000, 0.2, 40, 4), (20_000, 0.9, 80, 5)]),
            run("SOC", 1, [(10_000, 0.85, 50, 6)]),
            run("SOC", 2, [(10_000, 0.1, 40, 4), (500_000, 0.5, 1900, 9)]),
            run("OC", 0, [(500_000, 0.3, 1500, 9)]),
        ],
    }
    text = time_to_solve.markdown(results, ["SOC", "OC"], [0, 1, 2])
    assert "| 0 | 20,000 | 80 | 9 | 0.90 | 20,000 | 80 |" in text
    assert "| 2 | not reached within 500,000 | — | — | 0.50 | 500,000 | 1900 |" in text
    # Seeds 0 and 1 reached: 20,000 and 10,000 env steps, 80 and 50 s, 9 and 6 s of evaluation.
    assert "| mean ± std (2 of 3 reached) | 15,000 ± 7,071 | 65 ± 21 | 8 ± 2 | | | |" in text
    # The median of 20,000, 10,000 and seed 2 at its budget; of 80, 50 and seed 2's 1900 run seconds.
    assert "| median of 3 runs (1 not reached, counted at the budget and its run seconds) | 20,000 | 80 |" in text
    oc = text[text.index("## OC") :]
    assert "| median of 1 run (1 not reached, counted at the budget and its run seconds) | 500,000 | 1500 |" in oc
    assert "| mean ± std | none of 3 reached |" in oc
    assert "| 1 | not run (`--resume` runs it) |" in oc
    assert "## PPO-MiniGrid" not in text  # neither asked for nor run
    # Rows in the order asked for, then those only earlier runs have.
    text = time_to_solve.markdown(results, ["OC"], [0, 1, 2])
    assert text.index("## OC") < text.index("## SOC")
    assert "x86_64, 2 cores, torch 2.13.0" in text and "SOC seed 2 2.0, 30 s" in text
    assert "with the rows of" not in text
    results["protocol"]["rows_from"] = "tune_configs/studies/levers_doorkey.yaml"
    assert "with the rows of `tune_configs/studies/levers_doorkey.yaml`" in time_to_solve.markdown(
        results, ["SOC"], [0]
    )


def test_a_resume_with_another_protocol_is_refused(tmp_path):
    protocol = {"env": "MiniGrid-DoorKey-6x6-v0", "budget_scale": 1.0}
    time_to_solve.check_resumable({"protocol": dict(protocol)}, protocol, tmp_path)
    with pytest.raises(SystemExit, match="budget_scale"):
        time_to_solve.check_resumable({"protocol": {**protocol, "budget_scale": 0.01}}, protocol, tmp_path)
