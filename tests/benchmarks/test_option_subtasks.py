"""benchmarks/option_subtasks.py: which option owns each DoorKey sub-task, and whether two different ones do."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from benchmarks.option_subtasks import divides, last_checkpoint, owners, second_half_range
from soc_rllib.experiments.report.loading import TrialRun

NAMES = ["before_key", "key_held", "door_open"]


def subtasks(steps):
    """The analysis's sub-task block for a [option][sub-task] table of step counts."""
    totals = [sum(column) for column in zip(*steps)]
    share = [[count / totals[task] if totals[task] else 0.0 for task, count in enumerate(row)] for row in steps]
    return {"names": NAMES, "steps": steps, "option_share_of_subtask_steps": share}


def test_one_option_owning_everything_does_not_divide_the_task():
    # The committed seed-0 analysis of DoorKey-6x6: option 1 takes most steps of every sub-task.
    owned = owners(subtasks([[22, 1, 0], [64, 114, 107], [7, 5, 0]]))
    assert [option for _, option, _ in owned] == [1, 1, 1]
    assert owned[0][2] == pytest.approx(64 / 93)
    assert not divides(owned)


def test_two_options_owning_different_sub_tasks_divide_it():
    owned = owners(subtasks([[30, 2, 1], [5, 40, 20], [5, 8, 19]]))
    assert [option for _, option, _ in owned] == [0, 1, None]  # door open: 20/40 at most, not more than half
    assert divides(owned)


def test_a_sub_task_never_reached_has_no_owner():
    owned = owners(subtasks([[30, 0, 0], [10, 0, 0]]))
    assert owned[1][1] is None and math.isnan(owned[1][2])
    assert not divides(owned)


def test_the_last_checkpoint_is_the_highest_numbered(tmp_path):
    for number in (2, 10, 9):
        (tmp_path / f"checkpoint_{number:06d}").mkdir()
    assert last_checkpoint(tmp_path).name == "checkpoint_000010"
    with pytest.raises(FileNotFoundError, match="no checkpoint"):
        last_checkpoint(tmp_path / "checkpoint_000002")


def test_the_second_half_range_reads_only_reports_past_half_the_budget():
    steps_and_rates = [(10, 0.9), (50, 0.01), (60, 0.3), (80, None), (90, 0.05), (100, 0.5)]
    records = tuple({"env_steps": steps, "options/termination_rate": rate} for steps, rate in steps_and_rates)
    run = TrialRun({}, Path("run"), np.array([s for s, _ in steps_and_rates]), np.zeros(6), records=records)
    # 50 is not past half of 100; a report without the key counts for nothing.
    assert second_half_range(run, "options/termination_rate", 100) == (0.05, 0.3, 0.5)
    assert all(math.isnan(v) for v in second_half_range(run, "options/termination_rate", 400))
