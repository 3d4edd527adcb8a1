"""build_report on synthetic experiment directories written here (no Ray)."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import matplotlib
import matplotlib.pyplot
import numpy as np
import pytest

from soc_rllib.experiments import result_keys as keys
from soc_rllib.experiments.report import (
    TRIAL_COLUMNS,
    TRIALS_FILE,
    MetricRow,
    build_report,
    export_small_files,
    format_table,
    load_experiment,
)
from soc_rllib.experiments.storage import safe_label
from soc_rllib.experiments.trials import trial_key

BUDGET = 2000
ENV_A = "MovingBandits-v0 num_goals=2"
ENV_B = "MovingBandits-v0 num_goals=5"
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def trial(algorithm: str, environment: str, seed: int) -> dict:
    goals = 2 if environment == ENV_A else 5
    return {
        "trial_key": trial_key(algorithm, environment, seed),
        "algorithm": algorithm,
        "environment": environment,
        "env": "MovingBandits-v0",
        "env_config": {"num_goals": goals},
        "seed": seed,
        "hyperparameters": {},
    }


def line(steps: int, value: float) -> str:
    # json.dumps writes NaN as the bare token NaN, as Ray Tune's result.json does.
    return json.dumps(
        {"env_steps": steps, "eval_return": value, "train_return": 0.0, "time_total_s": 1.0, "node_id": "n"}
    )


def curve(c: float, steps=(0, 1000, 2000)) -> list[str]:
    """Returns (0, c, c) at steps (0, 1000, 2000): V = c, AUC = 1500 c / 2000 = 0.75 c, raw AUC = 1.5 c."""
    return [line(s, v) for s, v in zip(steps, (0.0, c, c), strict=True)]


def write_trial(root: Path, name: str, spec_trial: dict, lines: list[str] | None) -> None:
    directory = root / name
    directory.mkdir(parents=True)
    # A Tune config as the runner writes it: the grid axes name the planned trial.
    params = {key: spec_trial[key] for key in ("algorithm", "environment", "seed")}
    (directory / "params.json").write_text(json.dumps({**params, "run": {"grid_keys": []}}))
    if lines is not None:
        (directory / "result.json").write_text("".join(f"{text}\n" for text in lines))


def write_spec(root: Path, trials: list[dict], auc_versus: str | None) -> None:
    spec = {
        "name": "synthetic",
        "budget_env_steps": BUDGET,
        "auc_versus": auc_versus,
        "eval_explore": False,
        "trials": trials,
    }
    (root / "experiment_spec.json").write_text(json.dumps(spec))


SOC_A = [0.8, 0.9, 1.0]
OC_A = [0.1, 0.2, 0.3]
SOC_B = [0.5, 0.7]  # seed 2 partial
OC_B = [0.4]  # seed 1 empty result.json, seed 2 missing


@pytest.fixture
def experiment(tmp_path: Path) -> Path:
    root = tmp_path / "exp"
    root.mkdir()
    planned = [trial(a, e, s) for e in (ENV_A, ENV_B) for a in ("SOC", "OC") for s in range(3)]
    write_spec(root, planned, auc_versus="num_goals")
    for seed, c in enumerate(SOC_A):
        lines = curve(c)
        if seed == 0:
            lines.insert(1, '{"env_steps": 500, "eval_ret')  # a truncated, malformed line
        if seed == 2:
            lines.insert(2, line(1500, float("nan")))  # NaN evaluation: dropped
        write_trial(root, f"soc_a_{seed}", trial("SOC", ENV_A, seed), lines)
    for seed, c in enumerate(OC_A):
        lines = curve(c)
        if seed == 1:
            lines.append("[1, 2]")  # valid JSON, not a report: malformed
        write_trial(root, f"oc_a_{seed}", trial("OC", ENV_A, seed), lines)
    # A restart of OC seed 0 that got less far (and would change OC's numbers if used).
    write_trial(root, "oc_a_0_restart", trial("OC", ENV_A, 0), [line(0, 5.0), line(1000, 5.0)])
    for seed, c in enumerate(SOC_B):
        write_trial(root, f"soc_b_{seed}", trial("SOC", ENV_B, seed), curve(c))
    write_trial(root, "soc_b_2", trial("SOC", ENV_B, 2), [line(0, 0.0), line(1000, 0.3)])  # partial
    write_trial(root, "oc_b_0", trial("OC", ENV_B, 0), curve(OC_B[0]))
    write_trial(root, "oc_b_1", trial("OC", ENV_B, 1), [])  # empty result.json
    (root / "not_a_trial").mkdir()  # no params.json: ignored
    (root / "not_a_trial" / "result.json").write_text(line(0, 100.0) + "\n")
    return root


def mean(values):
    return sum(values) / len(values)


def std(values):
    m = mean(values)
    return math.sqrt(sum((v - m) ** 2 for v in values) / (len(values) - 1))


def test_load_experiment_counts_runs_duplicates_and_malformed_lines(experiment: Path):
    loaded = load_experiment(experiment)
    assert len(loaded.runs) == 11  # 12 planned, 1 missing; the restart counted once
    assert [t["trial_key"] for t in loaded.missing] == [trial_key("OC", ENV_B, 2)]
    assert loaded.malformed_lines == 2
    assert [p.name for p in loaded.duplicate_dirs] == ["oc_a_0_restart"]
    assert loaded.budget_env_steps == BUDGET and loaded.auc_versus == "num_goals"


def test_a_run_stopped_at_the_target_is_complete_where_the_file_stops_there(experiment: Path):
    spec_path = experiment / "experiment_spec.json"
    spec = json.loads(spec_path.read_text())
    # SOC B seed 2 stopped at 1,000 env steps with return 0.3; OC B seed 0 ran on to the budget at 0.4.
    spec["eval_stop_at_return"] = 0.3
    spec_path.write_text(json.dumps(spec))
    names = {run.directory.name for run in load_experiment(experiment).complete_runs()}
    assert "soc_b_2" in names and "oc_b_0" in names and "oc_b_1" not in names
    spec["eval_stop_at_return"] = 0.35
    spec_path.write_text(json.dumps(spec))
    assert "soc_b_2" not in {run.directory.name for run in load_experiment(experiment).complete_runs()}


def test_complete_runs_leave_out_partial_and_empty_ones(experiment: Path):
    complete = load_experiment(experiment).complete_runs()
    # SOC B seed 2 stopped at 1,000 of 2,000 env steps and OC B seed 1 never reported.
    assert sorted(run.directory.name for run in complete) == sorted(
        [*(f"soc_a_{s}" for s in range(3)), *(f"oc_a_{s}" for s in range(3)), "soc_b_0", "soc_b_1", "oc_b_0"]
    )


def test_build_report_values(experiment: Path):
    report = build_report(experiment)
    soc_v = report.row(ENV_A, "SOC", "V")
    assert soc_v.mean == pytest.approx(mean(SOC_A)) and soc_v.std == pytest.approx(std(SOC_A))
    assert (soc_v.n, soc_v.n_planned, soc_v.bold) == (3, 3, True)
    assert report.row(ENV_A, "SOC", "AUC").mean == pytest.approx(0.75 * mean(SOC_A))
    assert report.row(ENV_A, "SOC", "AUC_raw").mean == pytest.approx(1.5 * mean(SOC_A))
    assert report.row(ENV_A, "SOC", "AUC_raw").std == pytest.approx(1.5 * std(SOC_A))
    oc_v = report.row(ENV_A, "OC", "V")
    assert oc_v.mean == pytest.approx(mean(OC_A)) and not oc_v.bold  # the shorter restart is not used
    assert report.row(ENV_A, "OC", "AUC").mean == pytest.approx(0.75 * mean(OC_A))
    # Env B: SOC 2 complete of 3 (1 partial); OC 1 complete of 3 (1 empty, 1 missing): nobody to test against.
    soc_b = report.row(ENV_B, "SOC", "AUC")
    assert soc_b.mean == pytest.approx(0.75 * mean(SOC_B)) and (soc_b.n, soc_b.n_planned) == (2, 3)
    oc_b = report.row(ENV_B, "OC", "V")
    assert oc_b.mean == pytest.approx(0.4) and math.isnan(oc_b.std) and (oc_b.n, oc_b.n_planned) == (1, 3)
    assert not any(row.bold for row in report.rows if row.environment == ENV_B)
    counts = {
        (g.environment, g.algorithm): (len(g.complete), len(g.partial), len(g.no_results), len(g.missing))
        for g in report.groups
    }
    assert counts == {
        (ENV_A, "SOC"): (3, 0, 0, 0),
        (ENV_A, "OC"): (3, 0, 0, 0),
        (ENV_B, "SOC"): (2, 1, 0, 0),
        (ENV_B, "OC"): (1, 0, 1, 1),
    }


def test_an_exported_copy_rebuilds_the_same_numbers_without_checkpoints(experiment: Path, tmp_path: Path):
    report = build_report(experiment)
    checkpoint = experiment / "soc_a_0" / "checkpoint_000000"
    checkpoint.mkdir()
    (checkpoint / "state.pkl").write_bytes(b"weights")
    copy = export_small_files(experiment, tmp_path / "copy")
    assert not list(copy.rglob("checkpoint_*")) and not (copy / "not_a_trial").exists()
    assert (copy / "report.md").read_text() == report.markdown and list(copy.glob("curves_*.png"))
    rebuilt = build_report(copy, out_dir=tmp_path / "rebuilt")
    assert [(r.environment, r.algorithm, r.metric, r.mean, r.n) for r in rebuilt.rows] == [
        (r.environment, r.algorithm, r.metric, r.mean, r.n) for r in report.rows
    ]


def test_build_report_markdown(experiment: Path):
    report = build_report(experiment)
    text = (experiment / "report.md").read_text()
    assert text == report.markdown
    lines = text.splitlines()
    assert "Evaluation: greedy (explore=False)." in lines
    header = f"| | {ENV_A} V | {ENV_A} AUC | {ENV_B} V | {ENV_B} AUC |"
    assert header in lines
    soc_row = next(x for x in lines if x.startswith("| SOC |") and "AUC" not in x)
    cells = [c.strip() for c in soc_row.strip("|").split("|")]
    assert cells[0] == "SOC"
    assert cells[1] == "**0.90 ± 0.10**"
    assert cells[3] == "0.60 ± 0.14"
    oc_row = next(x for x in lines if x.startswith("| OC |"))
    oc_cells = [c.strip() for c in oc_row.strip("|").split("|")]
    assert oc_cells[1] == "0.20 ± 0.10"
    assert oc_cells[3] == "0.40 (n=1)"
    assert "- SOC on MovingBandits-v0 num_goals=5: 2/3 seeds complete, 1 partial (seed 2 at 1,000 env steps)" in lines
    assert (
        "- OC on MovingBandits-v0 num_goals=5: 1/3 seeds complete, 1 without results (seed 1), 1 missing (seed 2)"
        in lines
    )
    assert not any(x.startswith(f"- SOC on {ENV_A}") for x in lines)
    assert "2 malformed result line(s) skipped." in text
    assert "return × 1,000 env steps" in text and "Welch" in text and "ddof=1" in text


def test_build_report_csv(experiment: Path):
    build_report(experiment)
    with (experiment / "report.csv").open() as handle:
        reader = csv.DictReader(handle)
        assert tuple(reader.fieldnames) == (
            "environment",
            "algorithm",
            "metric",
            "mean",
            "std",
            "n",
            "n_planned",
            "bold",
        )
        rows = {(r["environment"], r["algorithm"], r["metric"]): r for r in reader}
    assert len(rows) == 2 * 2 * 3
    soc = rows[(ENV_A, "SOC", "AUC_raw")]
    assert float(soc["mean"]) == pytest.approx(1.5 * mean(SOC_A))
    assert (soc["n"], soc["n_planned"], soc["bold"]) == ("3", "3", "true")
    oc = rows[(ENV_B, "OC", "V")]
    assert (oc["std"], oc["n"], oc["n_planned"], oc["bold"]) == ("", "1", "3", "false")


EXPECTED = Path(__file__).parent / "expected_report"


@pytest.mark.parametrize("name", ["report.md", "report.csv", TRIALS_FILE])
def test_build_report_reproduces_the_expected_files(experiment: Path, name: str):
    # Written by the report before it was split into modules: any change to a table shows up here.
    build_report(experiment)
    assert (experiment / name).read_text(encoding="utf-8") == (EXPECTED / name).read_text(encoding="utf-8")


def test_build_report_figures(experiment: Path, tmp_path: Path):
    out = tmp_path / "out"
    report = build_report(experiment, out_dir=out)
    names = sorted(p.name for p in report.paths)
    assert names == sorted(
        [
            "report.md",
            "report.csv",
            "trials.csv",
            "curves_MovingBandits-v0_num_goals_2.png",
            "curves_MovingBandits-v0_num_goals_5.png",
            "auc_vs_num_goals.png",
        ]
    )
    for path in report.paths:
        assert path.parent == out and path.is_file()
        if path.suffix == ".png":
            assert path.read_bytes()[:8] == PNG_MAGIC and path.stat().st_size > 10_000
    assert not (experiment / "report.md").exists()


def test_build_report_leaves_the_matplotlib_backend_alone(experiment: Path, monkeypatch):
    # A notebook's inline backend must survive a report built in it.
    def refuse(backend, *args, **kwargs):
        raise AssertionError(f"the report switched matplotlib's backend to {backend!r}")

    monkeypatch.setattr(matplotlib, "use", refuse)
    monkeypatch.setattr(matplotlib.pyplot, "switch_backend", refuse)
    build_report(experiment)


def test_missing_algorithm_renders_dashes_and_no_auc_figure(tmp_path: Path):
    root = tmp_path / "exp2"
    root.mkdir()
    env = "MiniGrid-DoorKey-6x6-v0"
    planned = [
        {**trial(a, ENV_A, s), "environment": env, "trial_key": trial_key(a, env, s)}
        for a in ("SOC", "OC")
        for s in (0, 1)
    ]
    write_spec(root, planned, auc_versus=None)
    write_trial(root, "soc0", planned[0], curve(1.0))
    write_trial(root, "soc1", planned[1], curve(1.0))
    report = build_report(root)
    lines = report.markdown.splitlines()
    assert "| OC | — | — |" in lines
    assert "| SOC | 1.00 ± 0.00 | 0.75 ± 0.00 |" in lines  # zero variance, no opponent: not bold
    assert "- OC on MiniGrid-DoorKey-6x6-v0: 0/2 seeds complete, 2 missing (seeds 0, 1)" in lines
    assert sorted(p.name for p in report.paths) == [
        "curves_MiniGrid-DoorKey-6x6-v0.png",
        "report.csv",
        "report.md",
        "trials.csv",
    ]


def test_trials_csv_and_the_best_trial_of_each_group(experiment: Path):
    # SOC seed 2 on env A (V = 1.0) with its throughput, option duration and wall-clock at each report.
    best = experiment / "soc_a_2"
    reports = [(0, 0.0, 100.0, 3.0, 10.0), (1000, 1.0, 300.0, 5.0, 20.0), (2000, 1.0, 200.0, 4.0, 30.0)]
    (best / "result.json").write_text(
        "".join(
            json.dumps(
                {
                    keys.ENV_STEPS: steps,
                    keys.EVAL_RETURN: value,
                    keys.ENV_STEPS_PER_S: rate,
                    keys.MEAN_OPTION_DURATION: duration,
                    keys.WALL_CLOCK_S: wall,
                }
            )
            + "\n"
            for steps, value, rate, duration, wall in reports
        )
    )
    for name in ("checkpoint_000000", "checkpoint_000001"):
        (best / name).mkdir()
    # A partial run with the highest return of its group, which a best trial must not be.
    (experiment / "soc_b_2" / "result.json").write_text(f"{line(0, 0.0)}\n{line(1000, 0.99)}\n")
    report = build_report(experiment)

    with (experiment / TRIALS_FILE).open() as handle:
        reader = csv.DictReader(handle)
        assert tuple(reader.fieldnames) == TRIAL_COLUMNS
        rows = {row["trial_key"]: row for row in reader}
    assert len(rows) == 11  # every run once; the missing trial has no row
    row = rows[trial_key("SOC", ENV_A, 2)]
    assert (row["status"], row["env_steps"], float(row["V"]), float(row["AUC"])) == ("complete", "2000", 1.0, 0.75)
    assert float(row["env_steps_per_s"]) == pytest.approx(200.0)  # the mean of the three intervals
    assert (float(row["mean_option_duration_steps"]), float(row["wall_clock_s"])) == (4.0, 30.0)  # the last report
    assert row["checkpoint"] == str(best / "checkpoint_000001")
    partial = rows[trial_key("SOC", ENV_B, 2)]
    assert (partial["status"], partial["env_steps"], partial["V"], partial["AUC"]) == ("partial", "1000", "", "")
    assert rows[trial_key("OC", ENV_B, 1)]["status"] == "no results"

    lines = report.markdown.splitlines()
    assert f"| {ENV_A} | SOC | 2 | 1.000 | `{best / 'checkpoint_000001'}` |" in lines
    assert f"| {ENV_A} | OC | 2 | 0.300 | no checkpoint kept |" in lines
    assert f"| {ENV_B} | SOC | 1 | 0.700 | no checkpoint kept |" in lines


def test_format_table_and_safe_label():
    rows = [
        MetricRow("E", "A", "V", 0.5, 0.25, 2, 2, True),
        MetricRow("E", "B", "V", float("nan"), float("nan"), 0, 2, False),
    ]
    table = format_table(rows, (("V", "V"),))
    assert table.splitlines() == ["| | E V |", "|---|---|", "| A | **0.50 ± 0.25** |", "| B | — |"]
    assert safe_label("MovingBandits-v0 num_goals=5") == "MovingBandits-v0_num_goals_5"
    assert safe_label("a/b|c") == "a_b_c"


def test_missing_spec_is_a_clear_error(tmp_path: Path):
    with pytest.raises(FileNotFoundError, match=r"experiment_spec\.json"):
        build_report(tmp_path)


def test_runs_outside_the_plan_are_counted_not_merged(tmp_path: Path):
    root = tmp_path / "exp3"
    root.mkdir()
    planned = [trial("SOC", ENV_A, 0)]
    write_spec(root, planned, auc_versus=None)
    write_trial(root, "soc0", planned[0], curve(1.0))
    write_trial(root, "stray", trial("SOC", ENV_A, 7), curve(0.0))  # a seed the spec never planned
    loaded = load_experiment(root)
    assert loaded.unplanned_runs == 1 and not loaded.missing


def test_learning_curves_draw_each_seed_and_the_mean_within_the_returns_reached(experiment: Path):
    from soc_rllib.experiments.report.figures import curves_figure
    from soc_rllib.experiments.report.summary import summarise

    _, _, groups = summarise(load_experiment(experiment))
    groups_a = [g for g in groups if g.environment == ENV_A]
    _, ax, drawn = curves_figure(ENV_A, groups_a, ["SOC", "OC"], BUDGET)
    assert drawn == 2
    lines = ax.get_lines()
    assert len(lines) == 3 + 1 + 3 + 1  # SOC's 3 seeds and mean, OC's
    values = np.concatenate([np.asarray(l.get_ydata(), dtype=float) for l in lines])
    # A std band over SOC's seeds (mean 0.9, std 0.1) would reach 1.0 and OC's 0.1: the lines stay in [0, 1.0].
    assert np.nanmin(values) >= 0.0 and np.nanmax(values) <= max(SOC_A)
    mean_line = next(l for l in lines if l.get_label().startswith("SOC"))
    assert np.asarray(mean_line.get_ydata())[-1] == pytest.approx(mean(SOC_A))


def test_format_mean_std_takes_the_finite_values_in_the_given_format():
    from soc_rllib.experiments.report import format_mean_std

    # mean 2, sample std sqrt(((1-2)^2 + (3-2)^2) / 1) = 1.414...
    assert format_mean_std([1.0, 3.0, float("nan")]) == "2.00 ± 1.41"
    assert format_mean_std([1234.0, 5678.0], ",.0f") == "3,456 ± 3,142"  # std 4444 / sqrt 2
    assert format_mean_std([0.5]) == "0.50"
    assert format_mean_std([float("nan")]) == "—"
