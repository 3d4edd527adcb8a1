"""Sparse-reward Reacher (thesis 5.1): reward only when the fingertip touches the target.

Default tolerance: the thesis text says 0.003, the authors' public code uses
0.03, and the code is what produced the thesis's Reacher curves, so we default
to 0.03. It is also the setting with a learning signal: a uniformly random
policy reaches the target in 26.6% of 50-step episodes at 0.03 and in 1.0% at
0.003 (``benchmarks/env_stats.py``). Set ``tolerance=0.003`` for the text's
setting.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium.envs.mujoco.reacher_v5 import ReacherEnv

DEFAULT_TOLERANCE = 0.03


class SparseReacherEnv(ReacherEnv):
    """Gymnasium's Reacher-v5 with reward 1 and ``terminated`` within ``tolerance`` of the target.

    Observations are Reacher-v5's 10 values, as float32. The 50-step limit is
    the ``max_episode_steps`` of the registered id (a truncation, not a
    termination).
    """

    def __init__(self, tolerance: float = DEFAULT_TOLERANCE, **reacher_kwargs) -> None:
        if not tolerance > 0:
            raise ValueError(
                f"tolerance must be > 0 (thesis text 0.003, default {DEFAULT_TOLERANCE}), got {tolerance!r}"
            )
        self.tolerance = float(tolerance)
        super().__init__(**reacher_kwargs)
        base = self.observation_space
        self.observation_space = gym.spaces.Box(
            base.low.astype(np.float32), base.high.astype(np.float32), dtype=np.float32
        )

    def fingertip_distance(self) -> float:
        return float(np.linalg.norm(self.get_body_com("fingertip") - self.get_body_com("target")))

    def step(self, action):
        observation, _, _, truncated, info = super().step(action)
        distance = self.fingertip_distance()
        reached = distance <= self.tolerance
        info = {**info, "distance": distance, "is_success": reached}
        return observation, float(reached), bool(reached), truncated, info

    def _get_obs(self) -> np.ndarray:
        return super()._get_obs().astype(np.float32)
