"""Experiment files whose trials train within seconds (MiniGrid-Empty-5x5), and their results as read mid-run.

Importable as ``tiny_experiment`` because pytest puts this directory (that of the suite's ``conftest.py``) on
``sys.path``, as ``fast_config``.
"""

from __future__ import annotations

import json
from pathlib import Path


def tiny_experiment(
    name: str,
    *,
    budget: int,
    seeds: str = "[0, 1]",
    algorithms: str = "[OC]",
    resources: str = "num_env_runners: 0, num_envs_per_env_runner: 2, max_concurrent_trials: 1",
    extra: str = "",
) -> str:
    """The YAML of an experiment evaluated every 1,000 env steps on two episodes; ``extra`` adds top-level keys."""
    return f"""
name: {name}
algorithms: {algorithms}
environments: [MiniGrid-Empty-5x5-v0]
seeds: {seeds}
budget_env_steps: {budget}
evaluation: {{interval_env_steps: 1000, episodes: 2}}
training:
  num_steps_sampled_before_learning_starts: 200
  train_batch_size_per_learner: 160
  replay_ratio: 4
resources: {{{resources}}}
{extra}"""


def read_results(experiment_dir: Path) -> dict[str, list[dict]]:
    """Each trial's evaluations so far (its ``result.json`` lines), by trial key; trials yet to report left out."""
    runs = {}
    for path in experiment_dir.glob("*/result.json"):
        lines = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
        if lines:
            runs[lines[0]["trial_key"]] = lines
    return runs
