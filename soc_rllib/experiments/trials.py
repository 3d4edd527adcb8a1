"""A planned trial and the names it goes by: its report row and column, and the key Tune's config points at."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any


@dataclass(frozen=True)
class Trial:
    """One grid point: what a Tune trial trains, and the labels its report row and column get."""

    trial_key: str
    algorithm: str
    algorithm_name: str
    environment: str
    env: str
    env_config: dict[str, Any]
    env_modules: list[str]
    preset: str | None
    seed: int
    hyperparameters: dict[str, Any]
    training: dict[str, Any]
    env_schedule: list[dict[str, Any]] = field(default_factory=list)
    """Changes of task: ``{"after_episodes": n, "env_config": the whole env_config from then on}``, in order."""

    def to_dict(self) -> dict[str, Any]:
        return {name: getattr(self, name) for name in self.__dataclass_fields__}

    @classmethod
    def from_dict(cls, values: Mapping[str, Any]) -> Trial:
        return cls(**{name: values[name] for name in cls.__dataclass_fields__ if name in values})


def short(value: Any) -> str:
    """A compact label for a setting's value: 0.0005 -> 5e-04, [a, b] -> a+b."""
    if isinstance(value, float):
        return f"{value:.3g}"
    if isinstance(value, (list, tuple)):
        return "+".join(short(item) for item in value) or "none"
    return str(value)


def environment_label(name: str, env_config: Mapping[str, Any]) -> str:
    """A report column: the env's name and its env_config, e.g. ``MovingBandits-v0 num_goals=5``."""
    return " ".join([name, *(f"{key}={short(value)}" for key, value in env_config.items())])


def algorithm_label(base: str, point: Mapping[str, Any]) -> str:
    """A report row: the algorithm's label and its grid point, e.g. ``SOC num_options=2``."""
    return " ".join([base, *(f"{key}={short(value)}" for key, value in point.items())])


def trial_key(algorithm: str, environment: str, seed: int) -> str:
    return f"{algorithm} | {environment} | seed={seed}"


REPEAT_INDEX = "__trial_index__"
"""Tune's ``Repeater`` numbers the trials of one sampled point with it: the seed's index in the file's seeds."""


def trial_seed(config: Mapping[str, Any]) -> int:
    """A Tune trial's seed: a grid axis, or (an Optuna search) the seed its repeat index names."""
    if "seed" in config:
        return config["seed"]
    return config["run"]["seeds"][config[REPEAT_INDEX]]


def trial_key_of(config: Mapping[str, Any]) -> str:
    """The planned trial a Tune trial's config (its ``params.json``) points at: its grid axes name it."""
    point = {key: config[key] for key in config["run"]["grid_keys"]}
    return trial_key(algorithm_label(config["algorithm"], point), config["environment"], trial_seed(config))
