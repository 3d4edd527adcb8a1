"""A user's own environment: any gymnasium id or MODULE:CLASS, with modules imported on every worker."""

from __future__ import annotations

import csv
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from soc_rllib.cli import main
from soc_rllib.experiments import SpecError, parse_spec, plan
from soc_rllib.experiments.report import TRIALS_FILE

CARTPOLE = {
    "name": "cartpole",
    "algorithms": ["SOC", "OC", "PPO-MiniGrid"],
    "environments": ["CartPole-v1"],
    "seeds": 1,
    "budget_env_steps": 1000,
}


def test_a_gymnasium_id_without_a_preset_runs_the_library_defaults_and_the_plan_prints_them():
    spec = parse_spec({**CARTPOLE, "training": {}}, source="cartpole.yaml")
    assert {(t.env, t.preset) for t in spec.trials} == {("CartPole-v1", None)}
    text = plan(spec, cpus=2)
    assert "without a preset, the library's defaults" in text
    soc_line = next(line for line in text.splitlines() if line.strip().startswith("SOC:"))
    assert "gamma=0.99" in soc_line and "num_options=3" in soc_line and "lr=0.0005" in soc_line
    assert re.search(r"PPO-MiniGrid: gamma=0.99 lr=0.001$", text, flags=re.MULTILINE)
    preset = parse_spec({**CARTPOLE, "environments": [{"name": "CartPole-v1", "preset": "minigrid-doorkey"}]})
    assert "without a preset" not in plan(preset, cpus=2)


@pytest.mark.parametrize(
    "environment, expected",
    [
        ("CartPol-v1", r"environments\[0\]: unknown environment 'CartPol-v1'; allowed: .*MODULE:CLASS entry point"),
        (
            {"name": "Corridor-v0", "modules": ["not_a_module"]},
            r"environments\[0\]: cannot import module 'not_a_module': No module named 'not_a_module'",
        ),
        ("Corridor-v0", r"environments\[0\]: unknown environment 'Corridor-v0'"),  # its module not imported
        (
            "corridor_env:TextObservationEnv",
            r"environments\[0\]: corridor_env:TextObservationEnv's observation space Text\(.* not supported",
        ),
        ({"name": "CartPole-v1", "modules": "corridor_env"}, r"environments\[0\]\.modules: must be a list"),
        (
            {"name": "corridor_env:CorridorEnv", "env_config": {"length": 1}},
            r"environments\[0\]\.env_config: corridor_env:CorridorEnv refuses it: length must be >= 2",
        ),
    ],
)
def test_bad_environments_are_refused_in_one_line_before_ray(tmp_path, capsys, monkeypatch, environment, expected):
    import gymnasium as gym
    import ray

    monkeypatch.delitem(gym.registry, "Corridor-v0", raising=False)  # as if no test had imported its module yet

    path = tmp_path / "bad.yaml"
    path.write_text(
        f"name: bad\nalgorithms: [SOC]\nenvironments: [{environment!r}]\nseeds: 1\nbudget_env_steps: 100\n".replace(
            "'", '"'
        )
    )
    with pytest.raises(SpecError):
        parse_spec({**CARTPOLE, "environments": [environment]})
    was_running = ray.is_initialized()
    assert main(["tune", str(path), "--dry-run"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and re.match(
        rf"soc-rllib tune: error: {re.escape(str(path))}: {expected}", err
    ), err
    assert ray.is_initialized() == was_running


def test_the_schema_command_prints_the_experiment_files_json_schema(capsys):
    import json

    assert main(["schema"]) == 0
    schema = json.loads(capsys.readouterr().out)
    assert schema["additionalProperties"] is False
    assert set(schema["required"]) == {"name", "algorithms", "environments", "seeds", "budget_env_steps"}
    environment = schema["$defs"]["Environment"]
    assert environment["additionalProperties"] is False and "modules" in environment["properties"]
    assert "SOC" in schema["$defs"]["Algorithm"]["properties"]["name"]["enum"]


# One algorithm: what the test checks (the env's module imported on the driver and on a remote EnvRunner from
# the project directory) does not depend on which one trains.
USER_ENV = """
name: corridor
algorithms: [SOC]
environments:
  - {name: Corridor-v0, modules: [corridor_env], env_config: {length: 3, max_steps: 12}}
seeds: [0]
budget_env_steps: 600
evaluation: {interval_env_steps: 300, episodes: 2}
training:
  num_steps_sampled_before_learning_starts: 100
  train_batch_size_per_learner: 80
  sequence_length: 10
  burn_in_length: 2
  replay_ratio: 4
resources: {num_env_runners: 1, num_envs_per_env_runner: 1, max_concurrent_trials: 1}
max_failures: 0
"""


def test_a_users_env_from_a_module_outside_the_package_trains_on_a_remote_env_runner(ray_session, tmp_path):
    """As a user runs it: `soc-rllib tune` from the project directory that holds the env's module."""
    project = tmp_path / "project"
    project.mkdir()
    shutil.copy(Path(__file__).parents[1] / "corridor_env.py", project / "corridor_env.py")
    (project / "corridor.yaml").write_text(USER_ENV)
    env = {**os.environ, "RAY_ADDRESS": ray_session.get_runtime_context().gcs_address}
    command = [sys.executable, "-m", "soc_rllib.cli", "tune", "corridor.yaml", "--storage", "results", "--verbose", "0"]
    done = subprocess.run(command, check=False, cwd=project, env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    with (project / "results" / "corridor" / TRIALS_FILE).open() as f:
        rows = list(csv.DictReader(f))
    assert [row["algorithm"] for row in rows] == ["SOC"]
    assert all(row["status"] == "complete" and int(row["env_steps"]) >= 600 for row in rows), rows
