"""The thesis environments, registered by name for gymnasium, RLlib and Tune."""

from soc_rllib.envs.four_rooms import FourRoomsEnv
from soc_rllib.envs.minigrid import make_minigrid
from soc_rllib.envs.moving_bandits import MovingBanditsEnv
from soc_rllib.envs.registry import (
    FOUR_ROOMS,
    MOVING_BANDITS,
    SPARSE_REACHER,
    THESIS_MINIGRID,
    allowed_config_keys,
    check_env_config,
    check_env_name,
    check_spaces,
    env_names,
    import_modules,
    is_ours,
    make_env,
    register_all,
    register_user_env,
    token_groups,
)
from soc_rllib.envs.sparse_reacher import SparseReacherEnv

register_all()

__all__ = [
    "FOUR_ROOMS",
    "MOVING_BANDITS",
    "SPARSE_REACHER",
    "THESIS_MINIGRID",
    "FourRoomsEnv",
    "MovingBanditsEnv",
    "SparseReacherEnv",
    "allowed_config_keys",
    "check_env_config",
    "check_env_name",
    "check_spaces",
    "env_names",
    "import_modules",
    "is_ours",
    "make_env",
    "make_minigrid",
    "register_all",
    "register_user_env",
    "token_groups",
]
