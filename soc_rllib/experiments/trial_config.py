"""The RLlib config of one planned trial: preset, environment, overrides, resources, seed, evaluation."""

from __future__ import annotations

import json
from collections.abc import Mapping
from typing import Any

from soc_rllib.algorithms.soc.soc import SOCConfig
from soc_rllib.envs import register_user_env
from soc_rllib.experiments.algorithm_registry import ALGORITHMS
from soc_rllib.experiments.evaluation import counted_evaluation
from soc_rllib.experiments.trials import Trial

EVALUATE_ONLY_WHEN_ASKED = 10**9
"""An evaluation interval no trial reaches: the runner calls ``evaluate()`` itself every interval of env steps."""


def build_algorithm_config(
    trial: Trial,
    *,
    resources: Mapping[str, int],
    eval_episodes: int,
    eval_explore: bool = True,
    sampled: Mapping[str, Any] | None = None,
    checkpoint_replay_buffer: bool | None = None,
):
    """The trial's config; a user's env is registered with Ray first, so that every EnvRunner can build it."""
    config = _trained_config(trial, sampled)
    register_user_env(trial.env, trial.env_modules)
    config.environment(trial.env, env_config=dict(trial.env_config))
    if checkpoint_replay_buffer is not None and isinstance(config, SOCConfig):  # on-policy ones keep no buffer
        config.training(store_buffer_in_checkpoints=checkpoint_replay_buffer)
    if resources:
        config.env_runners(**resources)
    config.debugging(seed=trial.seed)
    # A crashed EnvRunner is replaced; a crashed trial is retried by Tune from its checkpoint.
    config.fault_tolerance(restart_failed_env_runners=True)
    # Each env's first episodes count, not the first to end (those over-represent short, successful ones). A
    # non-zero interval is what makes RLlib build the (local) evaluation EnvRunner.
    return counted_evaluation(config, eval_episodes, explore=eval_explore, interval=EVALUATE_ONLY_WHEN_ASKED)


def _trained_config(trial: Trial, sampled: Mapping[str, Any] | None = None):
    """The trial's preset with the algorithm's fixed settings and the file's (and a search's) on top."""
    config_class, fixed = ALGORITHMS[trial.algorithm_name]
    config = config_class.from_preset(trial.preset) if trial.preset else config_class()
    return config.training(**{**fixed, **trial.training, **(sampled or {})})


ENV_SETTINGS = frozenset({"env", "env_config"})
"""Not resolved settings: the trial names its env itself, whatever env its preset was written for."""


def resolved_settings(trial: Trial) -> dict[str, Any]:
    """The settings the trial trains with that differ from its config class's defaults, as JSON stores them.

    The plan stores a preset by name; these are its values, so that a resume or a carried-over run can tell
    a preset changed since; with the stored :func:`class_defaults`, a changed class default too.
    """
    config_class, _ = ALGORITHMS[trial.algorithm_name]
    configured, default = _trained_config(trial).to_dict(), config_class().to_dict()
    changed = {key: value for key, value in configured.items() if key not in ENV_SETTINGS and value != default.get(key)}
    return json.loads(json.dumps(changed, default=repr))


def class_defaults(algorithm_name: str) -> dict[str, Any]:
    """The defaults of the algorithm's config class that :func:`resolved_settings` are measured from, as JSON
    stores them, less the ones whose text names a memory address (a function's), which differs by process."""
    config_class, _ = ALGORITHMS[algorithm_name]
    stored = json.loads(json.dumps(config_class().to_dict(), default=repr))
    return {
        key: value for key, value in stored.items() if key not in ENV_SETTINGS and " at 0x" not in json.dumps(value)
    }
