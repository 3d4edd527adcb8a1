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


def search_plan(samples: int, options: str = "[2, 3]", budget: int = 2000) -> str:
    """A tiny Optuna search of OC over lr and num_options, ``samples`` points on seeds 0 and 1."""
    return tiny_experiment("searched", budget=budget) + (
        f"search:\n  algorithm: optuna\n  objective: auc_to_date\n  num_samples: {samples}\n"
        f"  space: {{lr: {{loguniform: [0.0001, 0.001]}}, num_options: {{choice: {options}}}}}\n"
    )


def collected_search(
    tmp_path: Path, samples: int, runs: list[tuple[dict, int, int, float, bool]], budget: int = 2000
) -> tuple[Path, Path]:
    """(the file, the collected copy) of a search of ``search_plan``, as ``report --copy-to`` keeps it.

    Each run is (sampled point, seed, env steps reached, last AUC, done): an evaluation every 1,000 env
    steps, the AUC rising to the last, its return the AUC, its last result marked ``done`` as Tune marks
    a trial ASHA stopped.
    """
    from soc_rllib.experiments import load_spec
    from soc_rllib.experiments.runner import write_spec

    tmp_path.mkdir(parents=True, exist_ok=True)
    spec_path = tmp_path / "searched.yaml"
    spec_path.write_text(search_plan(samples, budget=budget))
    spec = load_spec(spec_path)
    earlier = tmp_path / "committed" / spec.name
    write_spec(spec, str(earlier))
    for number, (point, seed, env_steps, auc, done) in enumerate(runs):
        trial = earlier / "trials" / f"OC_seed{seed}_{number:05d}"
        trial.mkdir(parents=True)
        params = {"algorithm": "OC", "environment": "MiniGrid-Empty-5x5-v0", "search": point}
        params |= {"run": {"grid_keys": [], "seeds": [0, 1]}, "__trial_index__": [0, 1].index(seed)}
        (trial / "params.json").write_text(json.dumps(params))
        lines = [
            {
                "env_steps": s,
                "eval_return": auc * s / env_steps,
                "auc_to_date": auc * s / env_steps,
                "timestamp": number,
            }
            for s in range(1000, env_steps + 1, 1000)
        ]
        lines[-1]["done"] = done
        (trial / "result.json").write_text("".join(json.dumps(line) + "\n" for line in lines))
    return spec_path, earlier
