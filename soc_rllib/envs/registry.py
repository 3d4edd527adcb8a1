"""Environment names usable from RLlib, Tune trials and remote EnvRunners.

gymnasium's registry lives in one process, so an id registered there is
unknown to a Ray worker that has not imported this package. Ray's own env
registry is stored in the cluster (GCS) and read by every worker, so each name
is registered there too: ``import soc_rllib`` in the driver is enough.

Beyond the thesis's domains, any gymnasium id works, and so does a
``MODULE:CLASS`` entry point; ``modules`` names what to import first (a user's
package that registers its envs with gymnasium). :func:`register_user_env`
puts such an env into Ray's registry with a creator that does the imports in
whichever process builds it, so remote EnvRunners and cluster nodes find it too.
"""

from __future__ import annotations

import functools
import importlib
import inspect
from collections.abc import Mapping, Sequence
from typing import Any

import gymnasium as gym
from ray.tune.registry import register_env

from soc_rllib.envs.four_rooms import FourRoomsEnv
from soc_rllib.envs.minigrid import PREFIX as MINIGRID_PREFIX
from soc_rllib.envs.minigrid import make_minigrid, minigrid_ids
from soc_rllib.envs.moving_bandits import MovingBanditsEnv
from soc_rllib.envs.sparse_reacher import SparseReacherEnv

MOVING_BANDITS = "MovingBandits-v0"
FOUR_ROOMS = "FourRooms-v0"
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
    FOUR_ROOMS: ("goal", "start", "slip_probability", "max_steps"),
}


def env_names() -> list[str]:
    """All names this package registers, thesis domains first."""
    others = [name for name in minigrid_ids() if name not in THESIS_MINIGRID]
    return [*THESIS_MINIGRID, MOVING_BANDITS, SPARSE_REACHER, FOUR_ROOMS, *others]


def is_ours(name: str) -> bool:
    """One of this package's names: a thesis domain, Moving Bandits, Sparse Reacher, Four Rooms or a MiniGrid id."""
    return name in _CONFIG_KEYS or (name.startswith(MINIGRID_PREFIX) and name in gym.registry)


def import_modules(modules: Sequence[str]) -> None:
    """Imports ``modules`` (a user's env package registering its ids); a ``ValueError`` naming a failed one."""
    for module in modules:
        try:
            importlib.import_module(module)
        except ImportError as error:
            raise ValueError(f"cannot import module {module!r}: {error}") from error


def _entry_point(name: str):
    """The class (or factory) of a ``MODULE:CLASS`` name."""
    module, _, attribute = name.partition(":")
    import_modules([module])
    try:
        return getattr(importlib.import_module(module), attribute)
    except AttributeError as error:
        raise ValueError(f"module {module!r} has no {attribute!r} (from the entry point {name!r})") from error


RLLIB_STYLE_PARAMETERS = ("config", "env_config")


def _build_entry_point(factory, config: dict[str, Any]) -> gym.Env:
    """``factory(**config)``, gymnasium's way; an env written RLlib's way, whose one parameter is its config dict
    (``def __init__(self, config=None)``, as RLlib's example envs), gets the dict itself."""
    try:
        parameters = list(inspect.signature(factory).parameters.values())
    except (TypeError, ValueError):  # a builtin or C extension: no signature to read
        parameters = []
    positional = (inspect.Parameter.POSITIONAL_ONLY, inspect.Parameter.POSITIONAL_OR_KEYWORD)
    if len(parameters) == 1 and parameters[0].name in RLLIB_STYLE_PARAMETERS and parameters[0].kind in positional:
        return factory(config)
    return factory(**config)


def check_env_name(name: str, modules: Sequence[str] = ()) -> None:
    """Raise ``ValueError`` naming the allowed envs when ``name`` is neither ours nor gymnasium's nor an entry point.

    ``modules`` are imported first, so that an id they register counts.
    """
    if is_ours(name):
        return
    import_modules(modules)
    if ":" in name:
        _entry_point(name)
        return
    if name in gym.registry:
        return
    raise ValueError(
        f"unknown environment {name!r}; allowed: "
        f"{', '.join([*THESIS_MINIGRID, MOVING_BANDITS, SPARSE_REACHER, FOUR_ROOMS])}, "
        f"any other MiniGrid id ({MINIGRID_PREFIX}...; `soc-rllib envs` lists them), any gymnasium id (one that "
        "a module of `modules` registers included) or a MODULE:CLASS entry point"
    )


def allowed_config_keys(name: str) -> tuple[str, ...] | None:
    """The ``env_config`` keys that env ``name`` accepts; None for a user's env (it checks its own)."""
    if not is_ours(name):
        return None
    return MINIGRID_CONFIG_KEYS if name.startswith(MINIGRID_PREFIX) else _CONFIG_KEYS[name]


def check_env_config(name: str, env_config: Mapping[str, Any] | None) -> dict[str, Any]:
    """Reject unknown ``env_config`` keys and a bad ``max_steps`` of our envs with a ``ValueError`` naming them."""
    config = dict(env_config or {})
    allowed = allowed_config_keys(name)
    if allowed is None:
        return config
    unknown = sorted(set(config) - set(allowed))
    if unknown:
        raise ValueError(f"unknown env_config key {unknown[0]!r} for {name}; allowed keys: {', '.join(allowed)}")
    max_steps = config.get("max_steps", 1)
    if isinstance(max_steps, bool) or not isinstance(max_steps, int) or max_steps < 1:
        raise ValueError(f"env_config key 'max_steps' for {name} must be an integer >= 1, got {max_steps!r}")
    return config


def token_groups(name: str, env_config: Mapping[str, Any] | None = None) -> tuple[tuple[int, ...], ...] | None:
    """The groups of features that env ``name`` declares as its observation's parts (one token each), or None
    for an env without them (its vector features become one token each, its image cells one each)."""
    if name != MOVING_BANDITS:
        return None
    config = dict(env_config or {})
    return MovingBanditsEnv.token_groups(config.get("num_goals", 2), config.get("variant", "redrawn"))


def make_env(name: str, env_config: Mapping[str, Any] | None = None, modules: Sequence[str] = ()) -> gym.Env:
    """Build env ``name`` from its ``env_config`` (an RLlib ``EnvContext`` or a dict), ``modules`` imported first."""
    config = check_env_config(name, env_config)
    if not is_ours(name):
        check_env_name(name, modules)
        return _build_entry_point(_entry_point(name), config) if ":" in name else gym.make(name, **config)
    if name.startswith(MINIGRID_PREFIX):
        return make_minigrid(name, **config)
    if name == SPARSE_REACHER:
        max_steps = config.pop("max_steps", SPARSE_REACHER_MAX_STEPS)
        return gym.make(name, max_episode_steps=max_steps, **config)
    return gym.make(name, **config)


def check_spaces(env: gym.Env, name: str) -> None:
    """A ``ValueError`` naming the space when SOC and the baselines cannot take ``env``'s spaces.

    Observations the networks do not read as they are (Discrete, Dict, Tuple, ...) are fine: the algorithms
    flatten them (``algorithms.connectors.FlattenObservationsMixin``); only spaces that do not flatten fail.
    """
    from soc_rllib.algorithms.connectors import flattens

    observation, action = env.observation_space, env.action_space
    if not flattens(observation):
        raise ValueError(
            f"{name}'s observation space {observation} is not supported: give a Box, a Discrete, MultiDiscrete or "
            "MultiBinary space, or a Dict or Tuple of them (flattened to one vector), or a uint8 image Box (H, W, C)"
        )
    if not (isinstance(action, gym.spaces.Discrete) or (isinstance(action, gym.spaces.Box) and len(action.shape) == 1)):
        raise ValueError(f"{name}'s action space {action} is not supported: give Discrete(n) or a 1-D Box")


def register_user_env(name: str, modules: Sequence[str] = ()) -> None:
    """Registers a user's env with Ray under ``name``; its creator imports ``modules`` where it runs."""
    if not is_ours(name):
        register_env(name, functools.partial(make_env, name, modules=tuple(modules)))


def _register_gymnasium_ids() -> None:
    if MOVING_BANDITS not in gym.registry:
        gym.register(MOVING_BANDITS, entry_point=MovingBanditsEnv)
    if FOUR_ROOMS not in gym.registry:
        gym.register(FOUR_ROOMS, entry_point=FourRoomsEnv)
    if SPARSE_REACHER not in gym.registry:
        gym.register(SPARSE_REACHER, entry_point=SparseReacherEnv, max_episode_steps=SPARSE_REACHER_MAX_STEPS)


def _register_ray_names() -> None:
    for name in env_names():
        register_env(name, functools.partial(make_env, name))


def register_all() -> None:
    """Make every name resolvable by gymnasium in this process and by Ray everywhere."""
    _register_gymnasium_ids()
    _register_ray_names()
