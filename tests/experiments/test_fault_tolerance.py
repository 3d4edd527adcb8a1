"""Faults in a run: a killed trial is retried from its checkpoint (replay buffer included), a killed EnvRunner replaced."""

from __future__ import annotations

import contextlib
import os
import signal
import threading
import time
from pathlib import Path

import psutil
from tiny_experiment import read_results, tiny_experiment

from soc_rllib.experiments import run_experiment
from soc_rllib.experiments.result_keys import REPLAY_BUFFER_ENV_STEPS

BUDGET = 3000
# Two trials one after the other; every evaluation (each 1,000 env steps) is checkpointed.
SPEC = tiny_experiment("faulty", budget=BUDGET, extra="checkpoint: {every_evaluations: 1}\nmax_failures: 2\n")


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
    assert set(pids[:restart]) == {killer.killed["pid"]}, "the lines of the killed process come first"
    steps = [line["env_steps"] for line in killed]
    assert steps == sorted(steps) and len(set(steps)) == len(steps), f"env steps went back: {steps}"
    # Resumed from a checkpoint, not from zero. Which one is Tune's race to win: the killer reads the storage copy
    # of result.json, which lags the driver's, and a retried trial restores that copy, so the line of a report
    # checkpointed just before the kill can be missing here while its checkpoint is the one resumed.
    assert steps[restart] > killer.killed["env_steps"] >= 1000
    # The retried trial replays the buffer of its checkpoint: every env step so far, not only those since the kill.
    buffer_steps = [line[REPLAY_BUFFER_ENV_STEPS] for line in killed]
    assert buffer_steps[restart] == steps[restart] > steps[restart] - steps[restart - 1]
    assert buffer_steps == steps, "the buffer (capacity 100k) holds every env step sampled"
    # The evaluation count is restored with the checkpoint: one evaluation per 1,000 env steps, across the restart.
    assert [line["evaluations"] for line in killed] == [step // 1000 for step in steps]
    assert steps[-1] >= BUDGET
    assert all(group.n_planned == len(group.complete) for group in summary.report.groups)


ENV_RUNNER_SPEC = tiny_experiment(
    "runner_killed",
    budget=BUDGET,
    seeds="[0]",
    algorithms="[SOC]",
    resources="num_env_runners: 1, num_envs_per_env_runner: 2",
    extra="max_failures: 0\n",
)


def env_runner_processes() -> list[psutil.Process]:
    """The remote EnvRunner actors of this test's own Ray (its raylet is a child of this process)."""
    found = []
    for process in psutil.Process().children(recursive=True):
        with contextlib.suppress(psutil.Error):
            if process.cmdline()[:1] and process.cmdline()[0].startswith("ray::SingleAgentEnvRunner"):
                found.append(process)
    return found


class KillEnvRunner(threading.Thread):
    """After the trial's first report, SIGKILL its remote EnvRunner."""

    def __init__(self, experiment_dir: Path):
        super().__init__(daemon=True)
        self.experiment_dir = experiment_dir
        self.killed_pid: int | None = None
        self.killed_after: dict | None = None
        self.stop = threading.Event()

    def run(self) -> None:
        while not self.stop.is_set():
            runs = read_results(self.experiment_dir)
            runners = env_runner_processes()
            if runs and len(runners) == 1:
                (lines,) = runs.values()
                self.killed_after = lines[-1]
                self.killed_pid = runners[0].pid
                os.kill(self.killed_pid, signal.SIGKILL)
                return
            time.sleep(0.2)


def test_a_killed_env_runner_is_replaced_and_the_trial_completes_in_its_process(ray_session, tmp_path):
    spec_path = tmp_path / "runner_killed.yaml"
    spec_path.write_text(ENV_RUNNER_SPEC)
    killer = KillEnvRunner(tmp_path / "results" / "runner_killed")
    killer.start()
    try:
        summary = run_experiment(spec_path, storage=tmp_path / "results", verbose=0)
    finally:
        killer.stop.set()
    assert killer.killed_pid is not None, "the EnvRunner was never killed"
    assert summary.num_errors == 0
    (lines,) = read_results(summary.experiment_dir).values()
    assert lines[-1]["env_steps"] >= BUDGET > killer.killed_after["env_steps"]
    # No retry of the trial (max_failures: 0): the same process trained on with a new EnvRunner.
    assert {line["pid"] for line in lines} == {killer.killed_after["pid"]}
    assert [line["evaluations"] for line in lines] == list(range(1, len(lines) + 1))
