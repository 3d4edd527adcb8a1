"""Checks shared by the configs of SOC, OC and A2C: one wording for one mistake."""

from __future__ import annotations

import math
import numbers

import numpy as np

from soc_rllib.envs import check_env_name


class ConfigError(ValueError):
    """A setting that cannot work, named with what to change."""


def fail(config, message: str) -> None:
    raise ConfigError(f"{type(config).__name__}: {message}")


def check_positive_ints(config, *names: str) -> None:
    for name in names:
        check_int(config, name, low=1)


def check_int(config, name: str, *, low: int) -> None:
    """``name`` is an integer >= ``low`` (a bool is not an integer here)."""
    value = getattr(config, name)
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
        fail(config, f"{name} must be an integer >= {low}, got {value!r}")


def check_number(
    config,
    name: str,
    *,
    low: float | None = None,
    high: float | None = None,
    low_open: bool = False,
    high_open: bool = False,
    none: str | None = None,
) -> None:
    """``name`` is a finite number within the bounds; ``none`` (what None means) allows None.

    The wording is ``NAME must be in (LOW, HIGH], got VALUE`` with both bounds,
    ``NAME must be > LOW`` (or ``>=``, ``<``, ``<=``) with one, ``NAME must be a
    finite number`` with none.
    """
    value = getattr(config, name)
    if value is None and none is not None:
        return
    real = isinstance(value, numbers.Real) and not isinstance(value, bool) and math.isfinite(value)
    inside = real and (
        (low is None or (value > low if low_open else value >= low))
        and (high is None or (value < high if high_open else value <= high))
    )
    if inside:
        return
    if low is not None and high is not None:
        allowed = f"in {'(' if low_open else '['}{low:g}, {high:g}{')' if high_open else ']'}"
    elif low is not None:
        allowed = f"{'>' if low_open else '>='} {low:g}"
    elif high is not None:
        allowed = f"{'<' if high_open else '<='} {high:g}"
    else:
        allowed = "a finite number"
    fail(config, f"{name} must be {allowed}{f', or None to {none}' if none else ''}, got {value!r}")


def check_learning_rate(config, name: str, *, none: str | None = None) -> None:
    """A learning rate > 0; a schedule (a list of ``[timestep, lr]`` pairs) is left to RLlib's ``Scheduler``."""
    if not isinstance(getattr(config, name), (list, tuple)):
        check_number(config, name, low=0, low_open=True, none=none)


def check_discount_and_clipping(config) -> None:
    """gamma in (0, 1] and grad_clip > 0 (or None), as every algorithm here discounts and clips."""
    check_number(config, "gamma", low=0, high=1, low_open=True)
    check_number(config, "grad_clip", low=0, low_open=True, none="switch clipping off")


def check_mechanisms(config) -> None:
    """The RIM sizes: positive, and top_k within the number of mechanisms."""
    check_positive_ints(config, "num_mechanisms", "mechanism_hidden_size", "value_size")
    top_k = config.top_k
    if isinstance(top_k, bool) or not isinstance(top_k, (int, np.integer)) or not 1 <= top_k <= config.num_mechanisms:
        fail(config, f"top_k must be an integer in [1, num_mechanisms={config.num_mechanisms}], got {top_k!r}")


def check_network_settings(config) -> None:
    """The settings SOC and A2C share (``network_settings.py``): positive sizes, Adam's epsilon > 0."""
    check_positive_ints(config, "encoder_hidden_size", "comm_num_heads", "comm_key_size")
    check_number(config, "adam_epsilon", low=0, low_open=True)


def check_env(config) -> None:
    """A named env must be ours or registered with Ray by the user."""
    if isinstance(config.env, str):
        from ray.tune.registry import ENV_CREATOR, _global_registry

        if not _global_registry.contains(ENV_CREATOR, config.env):
            check_env_name(config.env)
