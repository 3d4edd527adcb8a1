"""Environment names usable from RLlib, Tune trials and remote EnvRunners.

gymnasium's registry lives in one process, so an id registered there is
unknown to a Ray worker that has not imported this package. Ray's own env
registry is stored in the cluster (GCS) and read by every worker, so each name
is registered there too: ``import soc_rllib`` in the driver is enough.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping
from typing import Any

import gymnasium as gym
from ray.tune.registry import register_env

from soc_rllib.envs.minigrid import PREFIX as MINIGRID_PREFIX
from soc_rllib.envs.minigrid import make_minigrid, minigrid_ids
from soc_rllib.envs.moving_bandits import MovingBanditsEnv
from soc_rllib.envs.sparse_reacher import SparseReacherEnv

MOVING_BANDITS = "MovingBandits-v0"
SPARSE_REACHER = "SparseReacher-v0"
SPARSE_REACHER_MAX_STEPS = 50

# The MiniGrid domains of the thesis (any other MiniGrid-* id works as well).
THESIS_MINIGRID = (
    "MiniGrid-Empty-Random-6x6-v0",
    "MiniGrid-MultiRoom-N2-S4-v0",
    "MiniGrid-DoorKey-6x6-v0",
)
# The env_config keys each env accepts; values are checked by the env itself.
MINIGRID_CONFIG_KEYS = ("max_steps", "render_mode")
_CONFIG_KEYS = {
    MOVING_BANDITS: ("num_goals", "max_steps", "step_size", "goal_radius", "agent_start", "variant"),
    SPARSE_REACHER: ("tolerance", "max_steps", "render_mode"),
}


def env_names() -> list[str]:
    """All names this package registers, thesis domains first."""
    others = [name for name in minigrid_ids() if name not in THESIS_MINIGRID]
    return [*THESIS_MINIGRID, MOVING_BANDITS, SPARSE_REACHER, *others]


def check_env_name(name: str) -> None:
    """Raise ``ValueError`` naming the allowed envs when ``name`` is not one of ours."""
    if name in _CONFIG_KEYS or (name.startswith(MINIGRID_PREFIX) and name in gym.registry):
        return
    raise ValueError(
        f"unknown environment {name!r}; allowed: {', '.join([*THESIS_MINIGRID, MOVING_BANDITS, SPARSE_REACHER])} "
        f"or any other MiniGrid id ({MINIGRID_PREFIX}...; `soc-rllib envs` lists them)"
    )


def allowed_config_keys(name: str) -> tuple[str, ...]:
    """The ``env_config`` keys that env ``name`` accepts."""
    check_env_name(name)
    return MINIGRID_CONFIG_KEYS if name.startswith(MINIGRID_PREFIX) else _CONFIG_KEYS[name]


def check_env_config(name: str, env_config: Mapping[str, Any] | None) -> dict[str, Any]:
    """Reject unknown ``env_config`` keys and a bad ``max_steps`` with a ``ValueError`` naming them."""
    allowed = allowed_config_keys(name)
    config = dict(env_config or {})
    unknown = sorted(set(config) - set(allowed))
    if unknown:
        raise ValueError(f"unknown env_config key {unknown[0]!r} for {name}; allowed keys: {', '.join(allowed)}")
    max_steps = config.get("max_steps", 1)
    if isinstance(max_steps, bool) or not isinstance(max_steps, int) or max_steps < 1:
        raise ValueError(f"env_config key 'max_steps' for {name} must be an integer >= 1, got {max_steps!r}")
    return config


def make_env(name: str, env_config: Mapping[str, Any] | None = None) -> gym.Env:
    """Build env ``name`` from its ``env_config`` (an RLlib ``EnvContext`` or a dict)."""
    config = check_env_config(name, env_config)
    if name.startswith(MINIGRID_PREFIX):
        return make_minigrid(name, **config)
    if name == SPARSE_REACHER:
        max_steps = config.pop("max_steps", SPARSE_REACHER_MAX_STEPS)
        return gym.make(name, max_episode_steps=max_steps, **config)
    return gym.make(name, **config)


def _register_gymnasium_ids() -> None:
    if MOVING_BANDITS not in gym.registry:
        gym.register(MOVING_BANDITS, entry_point=MovingBanditsEnv)
    if SPARSE_REACHER not in gym.registry:
        gym.register(SPARSE_REACHER, entry_point=SparseReacherEnv, max_episode_steps=SPARSE_REACHER_MAX_STEPS)


def _register_ray_names() -> None:
    for name in env_names():
        register_env(name, functools.partial(make_env, name))


def register_all() -> None:
    """Make every name resolvable by gymnasium in this process and by Ray everywhere."""
    _register_gymnasium_ids()
    _register_ray_names()
