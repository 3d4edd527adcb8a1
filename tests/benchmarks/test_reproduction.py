"""benchmarks/reproduction.py: the committed tables are what the committed files give; the thesis comparison."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from benchmarks import reproduction
from soc_rllib.experiments import RunSummary, build_report
from soc_rllib.experiments.metrics import welch_p_value

STUDY_DOORKEY = Path(__file__).parents[2] / "benchmarks" / "results" / "doorkey_study" / "study_doorkey"


def test_the_committed_tables_are_those_the_committed_results_give():
    assert reproduction.main(["tables", "--check"]) == 0


def row(mean, std, n):
    return reproduction.MetricRow("E", "SOC", reproduction.METRIC_V, mean, std, n, n, False)


def test_ours_against_the_thesis_is_welchs_test_from_the_summary_statistics():
    assert reproduction.against_thesis(row(0.92, 0.12, 3), (0.92, 0.12)) == "match (p=1.00)"
    # t = 0.5 / sqrt(0.01^2 / 3 + 0.07^2 / 10) = 22.2 on about 9.6 degrees of freedom: far below 0.001.
    assert reproduction.against_thesis(row(0.54, 0.01, 3), (0.04, 0.07)).startswith("above (p=0.000")
    assert reproduction.against_thesis(row(0.04, 0.01, 3), (0.54, 0.07)).startswith("below")
    # One seed has no spread to test with.
    assert reproduction.against_thesis(row(0.9, float("nan"), 1), (0.5, 0.1)) == "—"


def test_a_collected_experiment_fills_its_column_from_its_trials_result_files(tmp_path):
    shutil.copytree(STUDY_DOORKEY, tmp_path / "reproduction_doorkey")
    loaded = {name: reproduction.load(name, tmp_path) for name in reproduction.EXPERIMENTS}
    assert loaded["reproduction_empty"] is None
    finals = []
    for result in sorted((tmp_path / "reproduction_doorkey" / "trials").glob("*/result.json")):
        lines = [json.loads(line) for line in result.read_text().splitlines() if line.strip()]
        finals.append(lines[-1]["eval_return"])
    expected = f"{np.mean(finals):.2f} ± {np.std(finals, ddof=1):.2f} (3)"
    (soc_line,) = [line for line in reproduction.minigrid_tables(loaded) if line.startswith("| SOC |")]
    assert soc_line.split(" | ")[1] == expected
    assert soc_line.split(" | ")[2] == "0.87 ± 0.17"
    assert loaded["reproduction_doorkey"].n_complete == loaded["reproduction_doorkey"].n_planned == 3
    (status,) = [line for line in reproduction.protocol_table(loaded) if "reproduction_doorkey" in line]
    assert "| 3/3 |" in status and "500,000" in status


def test_a_file_without_its_markers_is_refused(tmp_path):
    path = tmp_path / "README.md"
    with pytest.raises(SystemExit, match="markers"):
        reproduction.replaced("no markers here", "<!-- a -->", "<!-- b -->", "body", path)


def rows_of(**means_and_bold):
    return {
        ("E", name, reproduction.METRIC_V): reproduction.MetricRow(
            "E", name, reproduction.METRIC_V, mean, 0.1, 3, 3, bold
        )
        for name, (mean, bold) in means_and_bold.items()
    }


def test_the_verdict_says_where_soc_is_not_best():
    verdict = reproduction.soc_verdict
    assert "SOC best" in verdict(rows_of(SOC=(0.9, True), OC=(0.5, False)), "E", reproduction.METRIC_V, "V")
    assert "not significantly" in verdict(rows_of(SOC=(0.9, False), OC=(0.8, False)), "E", "V", "V")
    behind = verdict(rows_of(SOC=(0.5, False), OC=(0.6, False), PPO=(0.9, True)), "E", "V", "V")
    assert behind == "V: SOC (0.50) is not best; higher means: PPO (0.90), OC (0.60); PPO significantly best."
    assert "no complete run" in verdict(rows_of(OC=(0.6, False)), "E", "V", "V")


def test_collect_keeps_the_small_files_and_refuses_other_experiments(tmp_path, monkeypatch):
    ran = tmp_path / "results" / "reproduction_doorkey"
    shutil.copytree(STUDY_DOORKEY, ran)
    checkpoint = next((ran / "trials").iterdir()) / "checkpoint_000001"
    checkpoint.mkdir()
    monkeypatch.setattr(reproduction, "RESULTS", tmp_path / "committed")
    assert reproduction.main(["collect", str(ran)]) == 0
    copy = tmp_path / "committed" / "reproduction_doorkey"
    assert (copy / "report.md").is_file() and (copy / "experiment_spec.json").is_file()
    assert len(list(copy.glob("trials/*/result.json"))) == 3 and not list(copy.rglob("checkpoint_*"))
    with pytest.raises(SystemExit, match="not one of the reproduction's experiments"):
        reproduction.collect(tmp_path / "results" / "study_doorkey")


def test_the_chain_stops_at_an_incomplete_experiment_and_resumes_it(tmp_path, monkeypatch):
    calls = []

    def fake_run_experiment(path, *, storage, resume, carry_from):
        name = Path(path).stem
        calls.append((name, resume))
        assert carry_from is None, "nothing was committed before this chain"
        ran = Path(storage) / name
        shutil.copytree(STUDY_DOORKEY, ran, dirs_exist_ok=True)
        (ran / reproduction.TUNER_STATE_FILE).write_bytes(b"")
        if name == "reproduction_multiroom" and len(calls) == 2:  # interrupted: one seed short of the budget
            result = next((ran / "trials").glob("*/result.json"))
            result.write_text("\n".join(result.read_text().splitlines()[:5]) + "\n")
        return RunSummary(ran, 0, build_report(ran))

    monkeypatch.setattr(reproduction, "run_experiment", fake_run_experiment)
    monkeypatch.setattr(reproduction, "RESULTS", tmp_path / "committed")
    names = ["reproduction_empty", "reproduction_multiroom", "reproduction_doorkey"]
    assert not reproduction.run(tmp_path / "results", names)
    assert calls == [("reproduction_empty", False), ("reproduction_multiroom", False)]
    assert (tmp_path / "committed" / "reproduction_multiroom" / "report.md").is_file()
    calls.append(("(a rerun)", None))
    assert reproduction.run(tmp_path / "results", names)
    assert calls[3:] == [
        ("reproduction_empty", True),
        ("reproduction_multiroom", True),
        ("reproduction_doorkey", False),
    ]


def test_a_run_whose_storage_is_gone_carries_the_committed_trials_over(tmp_path, monkeypatch):
    committed = tmp_path / "committed" / "reproduction_doorkey"
    shutil.copytree(STUDY_DOORKEY, committed)
    carried = []

    def fake_run_experiment(path, *, storage, resume, carry_from):
        carried.append((resume, carry_from))
        ran = Path(storage) / Path(path).stem
        shutil.copytree(STUDY_DOORKEY, ran)
        return RunSummary(ran, 0, build_report(ran))

    monkeypatch.setattr(reproduction, "run_experiment", fake_run_experiment)
    monkeypatch.setattr(reproduction, "RESULTS", tmp_path / "committed")
    assert reproduction.run(tmp_path / "results", ["reproduction_doorkey"])
    assert carried == [(False, committed)]


def test_collect_replaces_an_earlier_copys_trials_only_when_the_run_holds_all_it_had_complete(tmp_path, monkeypatch):
    monkeypatch.setattr(reproduction, "RESULTS", tmp_path / "committed")
    committed = tmp_path / "committed" / "reproduction_doorkey"
    shutil.copytree(STUDY_DOORKEY, committed)
    stale = committed / "trials" / "SOC_lost_run_partial"
    shutil.copytree(next((committed / "trials").iterdir()), stale)
    result = stale / "result.json"
    result.write_text("\n".join(result.read_text().splitlines()[:3]) + "\n")  # a lost run's partial trial
    ran = tmp_path / "results" / "reproduction_doorkey"
    shutil.copytree(STUDY_DOORKEY, ran)
    short = min((ran / "trials").iterdir()) / "result.json"
    full = short.read_text()
    short.write_text("\n".join(full.splitlines()[:3]) + "\n")  # this run lacks one complete trial: keep the copy's
    reproduction.collect(ran)
    assert stale.is_dir()
    short.write_text(full)
    reproduction.collect(ran)
    assert not stale.exists(), "superseded by the run, which holds every complete trial"
    assert len(list(committed.glob("trials/*/result.json"))) == 3


def loaded_bandits(samples_by_row: dict[str, list[float]], goals: int = 5) -> dict:
    """The authors' Moving Bandits experiments with only ``goals`` collected: per row and seed, V = AUC = the value."""
    environment = f"authors-{goals}"
    rows, samples = {}, {}
    v, normalised, raw = reproduction.METRICS
    for algorithm, row_values in samples_by_row.items():
        for metric in (v, normalised, raw):
            values = [value * 150 for value in row_values] if metric == raw else row_values  # 150k env steps
            mean, std = float(np.mean(values)), float(np.std(values, ddof=1)) if len(values) > 1 else float("nan")
            rows[(environment, algorithm, metric)] = reproduction.MetricRow(
                environment, algorithm, metric, mean, std, len(values), 5, False
            )
            samples[(environment, algorithm, metric)] = values
    experiment = reproduction.Loaded(
        f"reproduction_mb_authors_{goals}goals", rows, samples, 150000.0, "sampled", [0, 1, 2], 15, 15, 0.0, [], []
    )
    return {name: (experiment if name == experiment.name else None) for name in reproduction.MOVING_BANDITS_AUTHORS}


def test_fig_5_7_gives_socs_lead_over_oc_and_the_causal_row_with_welchs_p(tmp_path):
    soc, oc, open_row = [0.6, 0.7, 0.8], [0.3, 0.4, 0.2], [0.5]
    loaded = loaded_bandits({"SOC": soc, "OC": oc, reproduction.NO_BOTTLENECK: open_row})
    lines = reproduction.moving_bandits_authors_tables(loaded)
    assert "| 2 | | `reproduction_mb_authors_2goals` not run yet | | | |" in lines
    assert "| 5 | 150,000 | SOC | 0.70 ± 0.10 (3) | 0.70 ± 0.10 | 105 ± 15 |" in lines
    (gap,) = [line for line in lines if line.startswith("| 5 | +")]
    p = welch_p_value(soc, oc)
    assert gap == f"| 5 | +0.40 (p={p:.2f}) | +0.40 (p={p:.2f}) | — |"  # one seed of the causal row: no test
    figure = tmp_path / "auc.png"
    assert reproduction.auc_versus_goals_figure(loaded, figure) and figure.stat().st_size > 0
    nothing = {name: None for name in reproduction.MOVING_BANDITS_AUTHORS}
    assert not reproduction.auc_versus_goals_figure(nothing, tmp_path / "none.png")


def test_fig_5_9_ranks_the_sharing_rows_by_mean_auc_beside_the_thesiss_ranking():
    aucs = {
        "SOC": [0.6, 0.7, 0.8],
        "JointP": [0.5, 0.6, 0.7],
        "SepV": [0.65, 0.75, 0.85],
        "SepComm": [0.1, 0.2, 0.3],
        "JointP+SepV": [0.72, 0.72, 0.72],
        "SepV+SepComm": [0.4, 0.5, 0.6],
        "JointP+SepV+SepComm": [0.9, 0.8, 0.85],
    }
    rows, samples = {}, {}
    for algorithm, values in aucs.items():
        for metric in reproduction.METRICS:
            mean, std = float(np.mean(values)), float(np.std(values, ddof=1))
            rows[("DoorKey-6x6", algorithm, metric)] = reproduction.MetricRow(
                "DoorKey-6x6", algorithm, metric, mean, std, 3, 3, False
            )
            samples[("DoorKey-6x6", algorithm, metric)] = values
    experiment = reproduction.Loaded(
        reproduction.SHARING, rows, samples, 250000.0, "sampled", [0, 1, 2], 21, 21, 0.0, [], []
    )
    lines = reproduction.sharing_table({reproduction.SHARING: experiment})
    by_row = {line.split(" | ")[0].lstrip("| "): line for line in lines if line.startswith("| ") and "---" not in line}
    assert by_row["SepComm"].endswith(
        f"| {-0.50:+.2f} (p={welch_p_value(aucs['SepComm'], aucs['SOC']):.2f}) | lowest | lowest |"
    )
    assert "| second lowest | above those |" in by_row["SepV+SepComm"]
    assert "| third lowest | second lowest |" in by_row["JointP"]
    assert "| — | 4 of 7 from the top | above those |" in by_row["SOC"], "no test of SOC against itself"
    assert "| 1 of 7 from the top |" in by_row["JointP+SepV+SepComm"]
    assert reproduction.sharing_table({reproduction.SHARING: None})[-2].endswith("not run yet.")
