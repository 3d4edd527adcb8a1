"""Checks shared by the configs of SOC, OC and A2C: one wording for one mistake."""

from __future__ import annotations

import numpy as np

from soc_rllib.envs import check_env_name


class ConfigError(ValueError):
    """A setting that cannot work, named with what to change."""


def fail(config, message: str) -> None:
    raise ConfigError(f"{type(config).__name__}: {message}")


def check_positive_ints(config, *names: str) -> None:
    for name in names:
        value = getattr(config, name)
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
            fail(config, f"{name} must be an integer >= 1, got {value!r}")


def check_mechanisms(config) -> None:
    """The RIM sizes: positive, and top_k within the number of mechanisms."""
    check_positive_ints(config, "num_mechanisms", "mechanism_hidden_size", "value_size")
    top_k = config.top_k
    if isinstance(top_k, bool) or not isinstance(top_k, (int, np.integer)) or not 1 <= top_k <= config.num_mechanisms:
        fail(config, f"top_k must be an integer in [1, num_mechanisms={config.num_mechanisms}], got {top_k!r}")


def check_env(config) -> None:
    """A named env must be ours or registered with Ray by the user."""
    if isinstance(config.env, str):
        from ray.tune.registry import ENV_CREATOR, _global_registry

        if not _global_registry.contains(ENV_CREATOR, config.env):
            check_env_name(config.env)
