"""A trial whose process is killed is retried from its checkpoint, replay buffer included; finished trials keep theirs."""

from __future__ import annotations

import json
import os
import signal
import threading
import time
from pathlib import Path

from soc_rllib.experiments import run_experiment
from soc_rllib.experiments.result_keys import REPLAY_BUFFER_ENV_STEPS

BUDGET = 3000
# Two trials one after the other; every evaluation (each 1,000 env steps) is checkpointed.
SPEC = f"""
name: faulty
algorithms: [OC]
environments: [MiniGrid-Empty-5x5-v0]
seeds: [0, 1]
budget_env_steps: {BUDGET}
evaluation: {{interval_env_steps: 1000, episodes: 2}}
training:
  num_steps_sampled_before_learning_starts: 200
  train_batch_size_per_learner: 160
  replay_ratio: 4
resources: {{num_env_runners: 0, num_envs_per_env_runner: 2, max_concurrent_trials: 1}}
checkpoint: {{every_evaluations: 1}}
max_failures: 2
"""


def read_results(experiment_dir: Path) -> dict[str, list[dict]]:
    runs = {}
    for path in experiment_dir.glob("*/result.json"):
        lines = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
        if lines:
            runs[lines[0]["trial_key"]] = lines
    return runs


class KillSecondTrial(threading.Thread):
    """Once the first trial has finished and the second has reported once, kill the second's process."""

    def __init__(self, experiment_dir: Path):
        super().__init__(daemon=True)
        self.experiment_dir = experiment_dir
        self.killed: dict | None = None
        self.finished_first: tuple[str, list[dict]] | None = None
        self.stop = threading.Event()

    def run(self) -> None:
        while not self.stop.is_set():
            runs = read_results(self.experiment_dir)
            finished = [key for key, lines in runs.items() if lines[-1]["env_steps"] >= BUDGET]
            running = [key for key, lines in runs.items() if lines[-1]["env_steps"] < BUDGET]
            if finished and running:
                self.finished_first = (finished[0], runs[finished[0]])
                self.killed = runs[running[0]][-1]
                os.kill(self.killed["pid"], signal.SIGKILL)
                return
            time.sleep(0.2)


def test_a_killed_trial_resumes_from_its_checkpoint(ray_session, tmp_path):
    spec_path = tmp_path / "faulty.yaml"
    spec_path.write_text(SPEC)
    experiment_dir = tmp_path / "results" / "faulty"
    killer = KillSecondTrial(experiment_dir)
    killer.start()
    try:
        summary = run_experiment(spec_path, storage=tmp_path / "results", verbose=0)
    finally:
        killer.stop.set()
    assert killer.killed is not None, "the second trial was never killed"
    assert summary.num_errors == 0

    runs = read_results(experiment_dir)
    key, lines_before = killer.finished_first
    assert runs[key] == lines_before, "the finished trial's results changed"

    killed = runs[killer.killed["trial_key"]]
    pids = [line["pid"] for line in killed]
    assert killer.killed["pid"] in pids and len(set(pids)) == 2, "the trial ran in a second process after the kill"
    restart = pids.index(next(pid for pid in pids if pid != killer.killed["pid"]))
    steps = [line["env_steps"] for line in killed]
    assert steps == sorted(steps) and len(set(steps)) == len(steps), f"env steps went back: {steps}"
    # Resumed at the checkpoint of the last report before the kill, not from zero.
    assert steps[restart - 1] == killer.killed["env_steps"]
    assert steps[restart] > killer.killed["env_steps"] >= 1000
    # The retried trial replays the buffer of its checkpoint: every env step so far, not only those since the kill.
    buffer_steps = [line[REPLAY_BUFFER_ENV_STEPS] for line in killed]
    assert buffer_steps[restart] == steps[restart] > steps[restart] - steps[restart - 1]
    assert buffer_steps == steps, "the buffer (capacity 100k) holds every env step sampled"
    assert [line["evaluations"] for line in killed] == list(range(1, len(killed) + 1))
    assert steps[-1] >= BUDGET
    assert all(group.n_planned == len(group.complete) for group in summary.report.groups)
