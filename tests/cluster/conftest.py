"""The two-node local cluster of ``cluster/local.sh``, started and stopped around a test."""

from __future__ import annotations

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
    """The processes of the local cluster's sessions (the ids local.sh keeps), as 'pid command' lines."""
    session_file = state_dir / "session"
    if not session_file.exists():
        return []
    sids = set(session_file.read_text().split())
    table = subprocess.run(["ps", "-e", "-o", "pid=,sid=,stat=,args="], capture_output=True, text=True, check=True)
    # Zombies have exited; they only wait for their (re-)parent to reap them.
    return [
        line for line in table.stdout.splitlines() if line.split()[1] in sids and not line.split()[2].startswith("Z")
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
        yield env
    finally:
        session_file = state_dir / "session"
        sessions = session_file.read_text() if session_file.exists() else ""  # with any add-worker's
        before = session_processes(state_dir)
        down = subprocess.run(
            [str(LOCAL_SH), "down"], check=False, env=env, capture_output=True, text=True, timeout=120
        )
        assert down.returncode == 0, down.stderr
    assert before, "the cluster had processes to stop"
    (state_dir / "session").write_text(sessions)  # down removed it; look the sessions up once more
    assert not session_processes(state_dir), "a process of the local cluster survived `local.sh down`"
    shutil.rmtree(state_dir, ignore_errors=True)
