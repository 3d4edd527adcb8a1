"""A whole node lost mid-experiment, as a preempted VM: its trials resume elsewhere from their checkpoints.

The driver runs against the two-node local cluster (``cluster/local.sh``); once a trial on the worker
node has reported, ``local.sh kill-worker`` SIGKILLs that node's raylet and everything it started. Every
trial must still reach its budget, the lost ones from their last checkpoint (replay buffer included) on
the head, with no evaluation row lost or repeated; then a SIGKILLed driver is finished by ``--resume``.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from tiny_experiment import read_results, tiny_experiment

from soc_rllib.experiments import build_report
from soc_rllib.experiments.result_keys import REPLAY_BUFFER_ENV_STEPS

REPO = Path(__file__).parents[2]
LOCAL_SH = REPO / "cluster" / "local.sh"
SOC_RLLIB = Path(sys.executable).parent / "soc-rllib"
BUDGET = 4000
# Four trials, two at a time (one per node), each evaluation checkpointed with its replay buffer.
SPEC = tiny_experiment(
    "node_loss",
    budget=BUDGET,
    seeds="[0, 1, 2, 3]",
    resources="num_env_runners: 0, num_envs_per_env_runner: 2, max_concurrent_trials: 2",
    extra="checkpoint: {every_evaluations: 1}\nmax_failures: 3\n",
)


def worker_node_id(address: str) -> str:
    """The id of the cluster's one node that is not the head, asked of Ray by a short driver."""
    code = (
        f"import ray; ray.init(address={address!r}, log_to_driver=False); "
        "print([n['NodeID'] for n in ray.nodes() if n['Alive'] and "
        "'node:__internal_head__' not in n['Resources']][0])"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True)
    return done.stdout.strip().splitlines()[-1]


def wait_for(condition, timeout: float, what: str):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = condition()
        if value:
            return value
        time.sleep(0.5)
    raise AssertionError(f"timed out waiting for {what}")


def start_driver(spec_path: Path, storage: Path, env: dict, *extra: str) -> subprocess.Popen:
    command = [str(SOC_RLLIB), "tune", str(spec_path), "--storage", str(storage), *extra]
    return subprocess.Popen(command, env=env, cwd=spec_path.parent, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)


def assert_every_trial_complete_without_lost_or_repeated_rows(experiment_dir: Path) -> dict[str, list[dict]]:
    runs = read_results(experiment_dir)
    assert len(runs) == 4
    for key, lines in runs.items():
        steps = [line["env_steps"] for line in lines]
        assert steps[-1] >= BUDGET, f"{key} stopped at {steps[-1]}"
        assert steps == sorted(set(steps)), f"{key}: env steps went back or repeated: {steps}"
        assert [line["evaluations"] for line in lines] == list(range(1, len(lines) + 1)), key
    report = build_report(experiment_dir)
    assert all(group.n_planned == len(group.complete) for group in report.groups)
    assert "All 4 planned trials are complete" in report.markdown
    return runs


@pytest.mark.slow
def test_a_lost_worker_node_costs_its_trials_only_the_steps_since_their_checkpoints(local_cluster, tmp_path):
    address = f"127.0.0.1:{local_cluster.get('SOC_RLLIB_GCS_PORT', '6380')}"
    env = {**local_cluster, "RAY_ADDRESS": address}
    spec_path = tmp_path / "node_loss.yaml"
    spec_path.write_text(SPEC)
    storage = tmp_path / "storage"  # one machine: the head sees the worker's checkpoints here
    experiment_dir = storage / "node_loss"
    worker = worker_node_id(address)
    driver = start_driver(spec_path, storage, env)
    try:

        def trial_running_on_the_worker():
            return {
                key: lines[-1]
                for key, lines in read_results(experiment_dir).items()
                if lines[-1]["node_id"] == worker and lines[-1]["env_steps"] < BUDGET
            }

        lost = wait_for(trial_running_on_the_worker, 300, "a trial to report from the worker node")
        killed = subprocess.run(
            [str(LOCAL_SH), "kill-worker"], check=False, env=local_cluster, capture_output=True, text=True, timeout=60
        )
        assert killed.returncode == 0, killed.stderr
        output, _ = driver.communicate(timeout=900)
    finally:
        if driver.poll() is None:
            driver.kill()
    assert driver.returncode == 0, output.decode()[-4000:]

    runs = assert_every_trial_complete_without_lost_or_repeated_rows(experiment_dir)
    for key, last_before in lost.items():
        lines = runs[key]
        restart = next(i for i, line in enumerate(lines) if line["pid"] != last_before["pid"])
        # Resumed from the last checkpoint before the loss, on the surviving node, with its replay buffer.
        assert lines[restart - 1]["env_steps"] >= last_before["env_steps"]
        assert {line["node_id"] for line in lines[restart:]} == {lines[restart]["node_id"]} != {worker}
        assert lines[restart][REPLAY_BUFFER_ENV_STEPS] == lines[restart]["env_steps"]


@pytest.mark.slow
def test_a_killed_driver_is_finished_by_resume(local_cluster, tmp_path):
    env = {**local_cluster, "RAY_ADDRESS": f"127.0.0.1:{local_cluster.get('SOC_RLLIB_GCS_PORT', '6380')}"}
    spec_path = tmp_path / "node_loss.yaml"
    spec_path.write_text(SPEC)
    storage = tmp_path / "storage"
    experiment_dir = storage / "node_loss"
    driver = start_driver(spec_path, storage, env)
    try:

        def a_trial_finished():
            runs = read_results(experiment_dir)
            finished = {key: lines for key, lines in runs.items() if lines[-1]["env_steps"] >= BUDGET}
            return finished if len(finished) < 4 else None

        finished_before = wait_for(a_trial_finished, 300, "a first trial to finish")
        os.kill(driver.pid, signal.SIGKILL)  # no orderly stop: Tune's last snapshot is all there is
        driver.wait(timeout=60)
    finally:
        if driver.poll() is None:
            driver.kill()
    resumed = start_driver(spec_path, storage, env, "--resume")
    output, _ = resumed.communicate(timeout=900)
    assert resumed.returncode == 0, output.decode()[-4000:]

    runs = assert_every_trial_complete_without_lost_or_repeated_rows(experiment_dir)
    for key, lines in finished_before.items():
        assert runs[key][: len(lines)] == lines, f"{key} lost rows it had finished"
