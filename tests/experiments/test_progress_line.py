"""The experiment's progress line: trials done and running, env steps of the total, elapsed and the ETA."""

from __future__ import annotations

import pickle
from types import SimpleNamespace

import pytest

from soc_rllib.experiments import runner
from soc_rllib.experiments.runner import EvaluationLines


class Clock:
    def __init__(self) -> None:
        self.now = 1000.0

    def __call__(self) -> float:
        return self.now


def trial(status: str, env_steps: int | None = None):
    return SimpleNamespace(status=status, last_result={} if env_steps is None else {"env_steps": env_steps})


@pytest.fixture
def clock(monkeypatch):
    clock = Clock()
    monkeypatch.setattr(runner.time, "monotonic", clock)
    return clock


def test_the_line_counts_trials_and_env_steps_and_gives_an_eta_from_this_runs_speed(clock):
    lines = EvaluationLines(planned_trials=4, total_env_steps=400_000, budget_env_steps=100_000)
    a, b, c, d = trial("RUNNING", 0), trial("RUNNING", 0), trial("PENDING"), trial("PENDING")
    first = lines.progress([a, b, c, d], a, {"env_steps": 20_000})
    assert first.startswith("progress: 0/4 trials done, 2 running; 20,000 of 400,000 env steps (5%); 0 s elapsed")
    assert first.endswith("ETA after the next report")
    a.last_result = {"env_steps": 20_000}
    clock.now += 100
    second = lines.progress([a, b, c, d], b, {"env_steps": 40_000})  # b's first report: nothing measured yet
    assert "60,000 of 400,000 env steps (15%); 2 min elapsed" in second and second.endswith("next report")
    b.last_result = {"env_steps": 40_000}
    third = lines.progress([a, b, c, d], a, {"env_steps": 60_000})  # a trained 40k in this run's 100 s
    assert "100,000 of 400,000 env steps (25%)" in third
    assert third.endswith("ETA 12 min at the 400 env steps/s measured in this run")  # 300k left at 400 per s


def test_a_trial_at_its_budget_is_done_and_carried_or_restored_trials_count_as_done(clock):
    lines = EvaluationLines(planned_trials=5, total_env_steps=500, budget_env_steps=100, carried_trials=2)
    restored = trial("TERMINATED", 100)  # a --resume: Tune restores the trials that had ended, with their results
    finishing = trial("RUNNING", 90)
    text = lines.progress([restored, finishing, trial("PENDING")], finishing, {"env_steps": 105})
    assert text.startswith("progress: 4/5 trials done, 0 running; 400 of 500 env steps (80%)")
    stopped = trial("TERMINATED", 30)  # ended early (a search's scheduler): its own env steps
    assert "2/5 trials done, 0 running; 130 of 500" in EvaluationLines(5, 500, 100).progress(
        [stopped, restored, trial("PENDING")], None, {}
    ).replace("progress: ", "")


def test_a_resumed_run_counts_its_own_time_not_the_hours_it_was_stopped(clock):
    started = EvaluationLines(planned_trials=2, total_env_steps=200, budget_env_steps=100)
    running = trial("RUNNING", 0)
    started.progress([running, trial("PENDING")], running, {"env_steps": 50})
    clock.now += 3 * 3600  # stopped for three hours, then resumed: Tune unpickles the callback of the first start
    resumed = pickle.loads(pickle.dumps(started))
    resumed.setup(stop=None, num_samples=1, total_num_samples=2)  # Tune's call as a fit starts
    running.last_result = {"env_steps": 50}
    text = resumed.progress([running, trial("PENDING")], running, {"env_steps": 50})
    assert "0 s elapsed; ETA after the next report" in text
    clock.now += 10
    text = resumed.progress([running, trial("PENDING")], running, {"env_steps": 90})
    assert text.endswith("10 s elapsed; ETA 28 s at the 4 env steps/s measured in this run")  # 110 left at 4 per s
