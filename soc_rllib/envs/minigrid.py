"""MiniGrid domains as the thesis uses them: the 7x7x3 partial view, no mission text."""

from __future__ import annotations

import gymnasium as gym
import minigrid  # noqa: F401  (registers the MiniGrid-* ids with gymnasium)

PREFIX = "MiniGrid-"


class PartialViewImage(gym.ObservationWrapper, gym.utils.RecordConstructorArgs):
    """Keep only the agent's egocentric image (MiniGrid's compact 3-channel encoding).

    Unlike MiniGrid's ``ImgObsWrapper`` it records its constructor arguments, so
    gymnasium can rebuild the wrapped env from its spec (``check_env`` does).
    """

    def __init__(self, env: gym.Env) -> None:
        gym.utils.RecordConstructorArgs.__init__(self)
        gym.ObservationWrapper.__init__(self, env)
        self.observation_space = env.observation_space["image"]

    def observation(self, observation):
        return observation["image"]


def minigrid_ids() -> list[str]:
    """Every MiniGrid id known to gymnasium."""
    return sorted(env_id for env_id in gym.registry if env_id.startswith(PREFIX))


def make_minigrid(env_id: str, **kwargs) -> gym.Env:
    """The MiniGrid env with only its image observation.

    The image stays ``uint8`` (replay buffers hold millions of them); networks
    convert it to float. Reward is MiniGrid's own ``1 - 0.9 * steps / max_steps``
    on success and 0 otherwise; episodes truncate at MiniGrid's ``max_steps``.
    """
    return PartialViewImage(gym.make(env_id, **kwargs))
