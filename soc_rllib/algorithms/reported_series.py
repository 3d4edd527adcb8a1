"""What a trial of an algorithm reports beyond the keys every trial has: each config class declares its own.

``experiments.result_keys`` asks a config's ``reported_series()`` for these, so a new algorithm lists its
Learner's metrics where it defines them, not in the runner.
"""

from __future__ import annotations

from dataclasses import dataclass

from ray.rllib.core.learner.learner import DEFAULT_OPTIMIZER


@dataclass(frozen=True)
class ReportedSeries:
    """An algorithm's own series: learner metrics, optimizers, option statistics, a replay buffer or not."""

    learner_metrics: tuple[str, ...]
    """The names its Learner logs under ``learners/default_policy`` (RLlib's per-optimizer ones are added)."""
    optimizers: tuple[str, ...] = (DEFAULT_OPTIMIZER,)
    """Its optimizers' names: RLlib logs a learning rate (and, clipping by global norm, a gradient norm) per optimizer."""
    option_metrics: tuple[str, ...] = ()
    """The option statistics its EnvRunners log under ``options``."""
    replay_buffer: bool = False
    """Whether it reports its replay buffer's size (the off-policy algorithms)."""
    algorithm_metrics: tuple[str, ...] = ()
    """Top-level values its ``training_step`` logs (the last one at each report)."""
