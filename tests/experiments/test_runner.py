"""The Tune runner end to end: an interrupted experiment resumes without rerunning finished trials."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from soc_rllib.experiments import SpecError, build_report, run_experiment
from soc_rllib.experiments.report import load_experiment

BUDGET = 2000
# Four short trials, one at a time, so that an interruption finds some finished and some not.
TINY = f"""
name: tiny
algorithms: [OC, SOC]
environments: [MiniGrid-Empty-5x5-v0]
seeds: [0, 1]
budget_env_steps: {BUDGET}
evaluation: {{interval_env_steps: 1000, episodes: 2}}
training:
  num_steps_sampled_before_learning_starts: 200
  train_batch_size_per_learner: 160
  replay_ratio: 4
resources: {{num_env_runners: 0, num_envs_per_env_runner: 2, max_concurrent_trials: 1}}
"""


def results_by_trial(experiment_dir: Path) -> dict[str, str]:
    """result.json text per trial key, for the trials whose results reached the budget."""
    finished = {}
    for path in experiment_dir.glob("*/result.json"):
        lines = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
        if lines and lines[-1]["env_steps"] >= BUDGET:
            finished[lines[-1]["trial_key"]] = path.read_text()
    return finished


def interrupt_after_first_finished_trial(command: list[str], experiment_dir: Path, env: dict) -> None:
    process = subprocess.Popen(command, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 240
        while not results_by_trial(experiment_dir) and process.poll() is None:
            assert time.monotonic() < deadline, "no trial finished in time"
            time.sleep(0.5)
        assert process.poll() is None, "the experiment ended before it could be interrupted"
        process.send_signal(signal.SIGINT)  # what Ctrl-C does: Tune saves its state and stops
        process.wait(timeout=120)
    finally:
        if process.poll() is None:
            process.kill()


def test_resume_skips_finished_trials_and_finishes_the_rest(ray_session, tmp_path):
    spec_path = tmp_path / "tiny.yaml"
    spec_path.write_text(TINY)
    storage = tmp_path / "results"
    experiment_dir = storage / "tiny"
    # The interrupted driver is another process on the suite's Ray instance.
    env = {**os.environ, "RAY_ADDRESS": ray_session.get_runtime_context().gcs_address}
    command = [sys.executable, "-m", "soc_rllib.cli", "tune", str(spec_path), "--storage", str(storage)]
    interrupt_after_first_finished_trial(command, experiment_dir, env)

    finished_before = results_by_trial(experiment_dir)
    assert 1 <= len(finished_before) < 4
    # A partial experiment still has a report: the unfinished trials are named, not fatal.
    partial = build_report(experiment_dir)
    assert "seeds complete" in partial.markdown
    assert sum(len(group.complete) for group in partial.groups) == len(finished_before)

    with pytest.raises(SpecError, match="already exists; pass --resume"):
        run_experiment(spec_path, storage=storage)
    changed = tmp_path / "changed" / "tiny.yaml"
    changed.parent.mkdir()
    changed.write_text(TINY.replace("seeds: [0, 1]", "seeds: [0, 2]"))
    with pytest.raises(SpecError, match="no longer plans the trials"):
        run_experiment(changed, storage=storage, resume=True)
    summary = run_experiment(spec_path, storage=storage, resume=True, verbose=0)

    assert summary.num_errors == 0
    finished_after = results_by_trial(experiment_dir)
    assert len(finished_after) == 4
    for key, text in finished_before.items():
        assert finished_after[key] == text, f"{key} was run again"
    experiment = load_experiment(experiment_dir)
    assert not experiment.missing and len(experiment.runs) == 4
    assert all(group.n_planned == len(group.complete) == 2 for group in summary.report.groups)
    assert (experiment_dir / "report.md").is_file() and (experiment_dir / "report.csv").is_file()


def test_resume_needs_an_experiment(tmp_path):
    spec_path = tmp_path / "tiny.yaml"
    spec_path.write_text(TINY)
    with pytest.raises(SpecError, match="nothing to resume"):
        run_experiment(spec_path, storage=tmp_path, resume=True)
