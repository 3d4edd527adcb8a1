"""Checks shared by the configs of SOC, OC, SAC, A2C and PPO: one wording for one mistake.

Every refusal goes through RLlib's ``AlgorithmConfig._value_error``: a
``ValueError``, or only a logged warning after
``config.experimental(_validate_config=False)``, as for RLlib's own checks.
"""

from __future__ import annotations

import math
import numbers

import numpy as np
import torch
from ray.rllib.algorithms.algorithm_config import NotProvided

from soc_rllib.envs import check_env_name


def fail(config, message: str) -> None:
    """Refuses a setting, naming the config class and what to change."""
    config._value_error(f"{type(config).__name__}: {message}")


def is_integer(value) -> bool:
    """A Python or numpy integer; a bool is not one here (``True`` is no count)."""
    return isinstance(value, (int, np.integer)) and not isinstance(value, bool)


def check_positive_ints(config, *names: str) -> None:
    for name in names:
        check_int(config, name, low=1)


def check_int(
    config,
    name: str,
    *,
    low: int,
    high: str | None = None,
    high_open: bool = False,
    unit: str | None = None,
    value=NotProvided,
) -> None:
    """``name`` is an integer >= ``low``; with ``high``, the setting bounding it, also <= it (< with ``high_open``).

    ``value`` stands for a setting that is no attribute (a key of a dict setting).
    The wording is ``NAME must be an integer >= LOW`` or ``... in [LOW, HIGH=VALUE]``
    (``)`` when open), ``(UNIT)`` after it when given.
    """
    if value is NotProvided:
        value = getattr(config, name)
    bound = None if high is None else getattr(config, high)
    if is_integer(value) and value >= low and (bound is None or (value < bound if high_open else value <= bound)):
        return
    allowed = f">= {low}" if high is None else f"in [{low}, {high}={bound}{')' if high_open else ']'}"
    fail(config, f"{name} must be an integer {allowed}{f' ({unit})' if unit else ''}, got {value!r}")


def check_bool(config, name: str) -> None:
    value = getattr(config, name)
    if not isinstance(value, bool):
        fail(config, f"{name} must be True or False, got {value!r}")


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
    check_int(config, "top_k", low=1, high="num_mechanisms")


def check_network_settings(config) -> None:
    """The settings SOC and A2C share (``network_settings.py``): positive sizes, Adam's epsilon > 0."""
    check_positive_ints(config, "encoder_hidden_size", "comm_num_heads", "comm_key_size")
    check_number(config, "adam_epsilon", low=0, low_open=True)


def check_env(config) -> None:
    """A named env must be ours or registered with Ray by the user."""
    if isinstance(config.env, str):
        from ray.tune.registry import ENV_CREATOR, _global_registry

        if not _global_registry.contains(ENV_CREATOR, config.env):
            try:
                check_env_name(config.env)
            except ValueError as error:
                fail(config, str(error))


def check_learner_device(config) -> None:
    """A GPU Learner needs a CUDA device in its own process; without one RLlib fails deep in its build.

    Checked where the Learner is built, not in ``validate``: Tune validates
    every trial's config on its driver, which may have no GPU while the
    trial's process has one.
    """
    if config.num_gpus_per_learner > 0 and not torch.cuda.is_available():
        why = "is built without CUDA" if torch.version.cuda is None else "finds no GPU"
        fail(
            config,
            f"num_gpus_per_learner={config.num_gpus_per_learner} needs a CUDA device, and this process sees none "
            f"(torch {torch.__version__} {why}); set num_gpus_per_learner=0 to train on the CPU",
        )
