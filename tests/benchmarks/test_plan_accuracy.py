"""benchmarks/plan_accuracy.py: the plan's rate and seconds per trial beside a committed run's."""

from __future__ import annotations

import csv
import statistics

import pytest

from benchmarks.plan_accuracy import REPO, RESULTS, committed_runs, rows_of, table
from soc_rllib.experiments.planning import MEASURED_ENV_STEPS_PER_S


def test_a_committed_run_is_set_beside_the_plan_of_its_file():
    run = RESULTS / "reproduction" / "reproduction_empty"
    assert committed_runs()["reproduction_empty"] == run
    rows = {row["row"]: row for row in rows_of(REPO / "tune_configs" / "reproduction" / "reproduction_empty.yaml", run)}
    assert set(rows) == {"SOC", "OC", "A2C", "A2C-RIM", "PPO-LSTM"}
    with (run / "trials.csv").open() as handle:
        soc = [float(r["env_steps_per_s"]) for r in csv.DictReader(handle) if r["algorithm"] == "SOC"]
    assert rows["SOC"]["measured"] == pytest.approx(statistics.median(soc))
    # one CPU of the measured two per trial, at the measured replay ratio: half the row's rate
    assert rows["SOC"]["assumed"] == pytest.approx(MEASURED_ENV_STEPS_PER_S["SOC"] / 2)
    assert rows["SOC"]["planned_s"] == pytest.approx(150_000 / rows["SOC"]["assumed"])
    text = table(list(rows.values()))
    assert "| reproduction_empty | SOC | 3 | 346 |" in text and "Wall-clock / plan over the 5 rows" in text
