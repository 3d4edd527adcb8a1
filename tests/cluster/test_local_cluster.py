"""The multi-node path with no cloud: a two-node local cluster runs the smoke config as a Ray job."""

from __future__ import annotations

import json
import os
import shutil
import socket
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

REPO = Path(__file__).parents[2]
LOCAL_SH = REPO / "cluster" / "local.sh"
RAY = Path(sys.executable).parent / "ray"


def session_processes(state_dir: Path) -> list[str]:
    """The processes of the local cluster's session (the id local.sh keeps), as 'pid command' lines."""
    session_file = state_dir / "session"
    if not session_file.exists():
        return []
    sid = session_file.read_text().strip()
    table = subprocess.run(["ps", "-e", "-o", "pid=,sid=,stat=,args="], capture_output=True, text=True, check=True)
    # Zombies have exited; they only wait for their (re-)parent to reap them.
    return [
        line for line in table.stdout.splitlines() if line.split()[1] == sid and not line.split()[2].startswith("Z")
    ]


def free_port() -> int:
    """A TCP port no one listens on now: the cluster's dashboard must not meet another Ray's 8265."""
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


@pytest.fixture
def local_cluster():
    """cluster/local.sh up, and down afterwards whatever happened; no process of it may survive."""
    # Short: Ray's socket paths under the temp dir must fit in 107 bytes.
    state_dir = Path(tempfile.mkdtemp(prefix="soc_cluster_", dir="/tmp"))
    env = {**os.environ, "SOC_RLLIB_CLUSTER_DIR": str(state_dir), "RAY": str(RAY)}
    env.setdefault("SOC_RLLIB_DASHBOARD_PORT", str(free_port()))
    up = subprocess.run([str(LOCAL_SH), "up"], check=False, env=env, capture_output=True, text=True, timeout=180)
    try:
        assert up.returncode == 0, up.stderr + (state_dir / "head.log").read_text()
        sid = (state_dir / "session").read_text().strip()
        yield env
    finally:
        before = session_processes(state_dir)
        down = subprocess.run(
            [str(LOCAL_SH), "down"], check=False, env=env, capture_output=True, text=True, timeout=120
        )
        assert down.returncode == 0, down.stderr
    assert before, "the cluster had processes to stop"
    (state_dir / "session").write_text(sid)  # down removed it; look the session up once more
    assert not session_processes(state_dir), "a process of the local cluster survived `local.sh down`"
    shutil.rmtree(state_dir, ignore_errors=True)


def test_ray_job_submit_runs_the_smoke_config_on_both_nodes(local_cluster, tmp_path):
    status = subprocess.run(
        [str(LOCAL_SH), "status"], check=False, env=local_cluster, capture_output=True, text=True, timeout=60
    )
    assert status.returncode == 0 and status.stdout.count(" node_") == 2, status.stdout

    storage = tmp_path / "storage"  # one machine: every node sees this path
    jobs_address = f"http://127.0.0.1:{local_cluster['SOC_RLLIB_DASHBOARD_PORT']}"
    job = subprocess.run(
        [
            str(RAY), "job", "submit", "--address", jobs_address, "--working-dir", ".", "--",
            "soc-rllib", "tune", "tune_configs/smoke.yaml", "--smoke", "--storage", str(storage),
        ],
        cwd=REPO, env=local_cluster, capture_output=True, text=True, timeout=600, check=False,
    )  # fmt: skip
    assert job.returncode == 0, job.stdout[-4000:] + job.stderr[-4000:]
    assert "succeeded" in job.stdout + job.stderr

    experiment_dir = storage / "smoke"
    assert (experiment_dir / "report.md").is_file() and (experiment_dir / "report.csv").is_file()
    assert list(experiment_dir.glob("curves_*.png"))
    node_ids = set()
    for path in experiment_dir.glob("*/result.json"):
        results = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
        assert results and results[-1]["env_steps"] >= 2000
        node_ids |= {result["node_id"] for result in results}
    assert len(node_ids) == 2, f"the two trials ran on nodes {node_ids}, not on both nodes"
