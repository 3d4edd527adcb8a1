"""CartPole-v1 with its rewards multiplied by a constant: does a setting learn the same at another reward scale?

``benchmarks.reward_scale:ScaledCartPole`` is an entry point an experiment file names with
``env_config: {scale: 100}``; the episode's dynamics, length and termination are CartPole-v1's, only each
step's reward (1) becomes ``scale``. Ray's workers import it from the driver's working directory, the
repository's root (``soc-rllib tune`` is run from there). Used by ``tune_configs/studies/study_reward_scale.yaml``
(``benchmarks/results/cartpole.md``).
"""

from __future__ import annotations

import gymnasium as gym


class ScaledCartPole(gym.Wrapper):
    """CartPole-v1 whose every reward is multiplied by ``scale`` (> 0)."""

    def __init__(self, scale: float = 1.0, max_episode_steps: int = 500) -> None:
        if not scale > 0:
            raise ValueError(f"scale must be > 0, got {scale!r}")
        super().__init__(gym.make("CartPole-v1", max_episode_steps=max_episode_steps))
        self.scale = float(scale)

    def step(self, action):
        observation, reward, terminated, truncated, info = self.env.step(action)
        return observation, reward * self.scale, terminated, truncated, info
