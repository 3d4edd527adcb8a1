"""The multi-node path with no cloud: a two-node local cluster runs the smoke config as a Ray job."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).parents[2]
LOCAL_SH = REPO / "cluster" / "local.sh"
RAY = Path(sys.executable).parent / "ray"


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
