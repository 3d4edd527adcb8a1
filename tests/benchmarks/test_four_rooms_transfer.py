"""benchmarks/four_rooms_transfer.py: episodes to learn and to recover, by the study's rule, on hand-made results."""

from __future__ import annotations

import math
from types import SimpleNamespace

import pytest

from benchmarks import four_rooms_transfer


def record(episodes: int, length: float, task: int, changed_at: float = math.nan) -> dict:
    return {"episodes": episodes, "train_episode_len": length, "task": task, "task_changed_at_episodes": changed_at}


def run(records: list[dict], seed: int = 0):
    trial = {"env_config": {}, "env_schedule": [{"after_episodes": 1000, "env_config": {"goal": [9, 10]}}]}
    return SimpleNamespace(records=tuple(records), trial=trial, seed=seed)


def test_the_thresholds_are_twice_the_optimal_mean_episode_length_of_each_goal():
    assert four_rooms_transfer.optimal_episode_length((7, 9)) == pytest.approx(12.06, abs=0.01)
    numbers = four_rooms_transfer.run_numbers(run([record(10, 500.0, 0)]), factor=2.0)
    assert numbers["thresholds"] == pytest.approx([24.11, 27.43], abs=0.01)


def test_episodes_to_learn_and_to_recover_count_from_the_start_and_from_the_change():
    records = [
        record(200, 300.0, 0),
        record(600, 23.0, 0),  # learned the east hallway (<= 24.1) at 600 episodes
        record(1000, 15.0, 0),
        record(1100, 80.0, 1, 1003),  # the change at 1,003 episodes; not yet back (> 27.4)
        record(1400, 27.0, 1, 1003),  # back at 1,400: 397 after the change
    ]
    numbers = four_rooms_transfer.run_numbers(run(records), factor=2.0)
    assert (numbers["episodes_to_learn"], numbers["learned"]) == (600, True)
    assert numbers["changed_at_episodes"] == 1003
    assert (numbers["episodes_to_recover"], numbers["recovered"]) == (397, True)


def test_a_run_that_never_recovers_counts_at_its_last_report_and_is_marked():
    records = [record(500, 20.0, 0), record(1200, 90.0, 1, 1001), record(1500, 60.0, 1, 1001)]
    numbers = four_rooms_transfer.run_numbers(run(records), factor=2.0)
    assert (numbers["episodes_to_recover"], numbers["recovered"]) == (499, False)
    before_any_change = four_rooms_transfer.run_numbers(run([record(500, 20.0, 0)]), factor=2.0)
    assert math.isnan(before_any_change["episodes_to_recover"]) and not before_any_change["recovered"]
