"""benchmarks/actor_critic_signal.py: entropy and gradient norm at the first, middle and last report."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from benchmarks.actor_critic_signal import ENTROPY, table, value_at
from soc_rllib.experiments.report.loading import TrialRun


def run_with(values):
    records = tuple({"env_steps": 10 * (i + 1), ENTROPY: value} for i, value in enumerate(values))
    return TrialRun(
        trial={},
        directory=Path("."),
        env_steps=np.arange(len(values)),
        eval_return=np.zeros(len(values)),
        records=records,
    )


def test_the_first_half_and_last_reports_skip_missing_values():
    run = run_with([1.9, None, 1.5, float("nan"), 1.2, 0.8])  # finite: 1.9, 1.5, 1.2, 0.8
    assert value_at(run, ENTROPY, 0.0) == 1.9
    assert value_at(run, ENTROPY, 0.5) == 1.2, "ceil(0.5 * 3) = the third finite report"
    assert value_at(run, ENTROPY, 1.0) == 0.8
    assert math.isnan(value_at(run_with([None, None]), ENTROPY, 0.5))


def test_the_committed_reproduction_gives_a_row_per_actor_critic_and_domain():
    rows = [line for line in table().splitlines()[2:] if line]
    assert [(cells[1].strip(), cells[2].strip()) for cells in (row.split("|") for row in rows)] == [
        (domain, algorithm)
        for domain in ("Empty-Random-6x6", "MultiRoom-N2-S4", "DoorKey-6x6")
        for algorithm in ("A2C", "A2C-RIM")
    ]
