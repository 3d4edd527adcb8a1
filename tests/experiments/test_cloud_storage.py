"""``--storage s3://...``: an experiment, its report and its resume on a local S3 server (moto's server mode)."""

from __future__ import annotations

import json
import socket
import subprocess
import sys
import time
import urllib.request
from contextlib import closing

import pyarrow.fs as pafs
import pytest

from soc_rllib.cli import main
from soc_rllib.experiments.storage import display, join

SPEC = """
name: cloudy
algorithms: [OC]
environments: [MiniGrid-Empty-5x5-v0]
seeds: [0]
budget_env_steps: 600
evaluation: {interval_env_steps: 600, episodes: 1}
training:
  num_steps_sampled_before_learning_starts: 100
  train_batch_size_per_learner: 80
  sequence_length: 10
  burn_in_length: 2
  replay_ratio: 2
resources: {num_env_runners: 0, num_envs_per_env_runner: 2}
"""
SERVER_START_TIMEOUT_S = 60


def free_port() -> int:
    with closing(socket.socket()) as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


@pytest.fixture
def s3_prefix():
    """``s3://KEY:SECRET@bucket/prefix?endpoint_override=...`` on a moto S3 server started for this test."""
    port = free_port()
    server = subprocess.Popen(
        [sys.executable, "-m", "moto.server", "-H", "127.0.0.1", "-p", str(port)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        deadline = time.monotonic() + SERVER_START_TIMEOUT_S
        while True:
            try:
                urllib.request.urlopen(f"http://127.0.0.1:{port}/moto-api/", timeout=5)
                break
            except OSError:
                assert time.monotonic() < deadline, "moto's S3 server did not start"
                time.sleep(0.2)
        options = f"endpoint_override=127.0.0.1:{port}&scheme=http&region=us-east-1"
        bucket_fs, _ = pafs.FileSystem.from_uri(f"s3://test:test@bucket?{options}&allow_bucket_creation=true")
        bucket_fs.create_dir("bucket")
        yield f"s3://test:test@bucket/prefix?{options}"
    finally:
        server.terminate()
        server.wait(timeout=30)


def test_an_experiment_reports_and_resumes_on_s3(ray_session, s3_prefix, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)  # nothing may land in a local ./results
    spec_path = tmp_path / "cloudy.yaml"
    spec_path.write_text(SPEC)
    fs, _ = pafs.FileSystem.from_uri(s3_prefix)

    assert main(["tune", str(spec_path), "--storage", s3_prefix, "--verbose", "0"]) == 0
    out = capsys.readouterr().out
    assert "experiment: s3://bucket/prefix/cloudy" in out and "test:test" not in out
    assert not (tmp_path / "results").exists() and not (tmp_path / "s3:").exists()
    stored = {info.path for info in fs.get_file_info(pafs.FileSelector("bucket/prefix/cloudy", recursive=True))}
    assert {"bucket/prefix/cloudy/experiment_spec.json", "bucket/prefix/cloudy/report.md"} <= stored
    (results,) = [path for path in stored if path.endswith("/result.json")]
    checkpoints = sorted(path for path in stored if path.rsplit("/", 1)[-1].startswith("checkpoint_"))
    assert checkpoints, "the trial's checkpoints are in the bucket"
    with fs.open_input_stream(results) as stream:
        lines = [json.loads(line) for line in stream.read().decode().splitlines() if line.strip()]
    assert lines and lines[-1]["env_steps"] >= 600 and lines[-1]["replay_buffer/env_steps"] > 0

    experiment = join(s3_prefix, "cloudy")
    assert main(["report", experiment]) == 0
    report = capsys.readouterr().out
    assert "1/1 planned trials complete" in report
    # The best trial's checkpoint is named where it is, without the credentials or the endpoint.
    assert f"`{display(join(s3_prefix, checkpoints[-1].removeprefix('bucket/prefix/')))}`" in report

    assert main(["tune", str(spec_path), "--storage", s3_prefix]) == 2
    assert "s3://bucket/prefix/cloudy already exists; pass --resume" in capsys.readouterr().err
    assert main(["tune", str(spec_path), "--storage", s3_prefix, "--resume", "--verbose", "0"]) == 0
    assert "1/1 planned trials complete" in capsys.readouterr().out
    with fs.open_input_stream(results) as stream:
        resumed = [json.loads(line) for line in stream.read().decode().splitlines() if line.strip()]
    assert resumed == lines, "the finished trial was not run again"
