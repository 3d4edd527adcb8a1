"""A user's own environment, outside the package: what `modules:` and `MODULE:CLASS` entries load in tests.

Importing this module registers ``Corridor-v0`` with gymnasium, as a user's env package would.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np


class CorridorEnv(gym.Env):
    """Walk right along a corridor of ``length`` cells; reward 1 at its end. Vector observation, 2 actions."""

    def __init__(self, length: int = 4, max_steps: int = 20) -> None:
        if length < 2:
            raise ValueError(f"length must be >= 2, got {length!r}")
        self.length, self.max_steps = length, max_steps
        self.observation_space = gym.spaces.Box(0.0, 1.0, shape=(length,), dtype=np.float32)
        self.action_space = gym.spaces.Discrete(2)  # left, right
        self._cell = self._steps = 0

    def _observation(self) -> np.ndarray:
        return np.eye(self.length, dtype=np.float32)[self._cell]

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self._cell = self._steps = 0
        return self._observation(), {}

    def step(self, action):
        self._cell = int(np.clip(self._cell + (1 if action == 1 else -1), 0, self.length - 1))
        self._steps += 1
        reached = self._cell == self.length - 1
        return self._observation(), float(reached), reached, not reached and self._steps >= self.max_steps, {}


class DictObservationEnv(CorridorEnv):
    """The corridor behind a Dict observation (a Box and a Discrete copy of the cell): the algorithms flatten it."""

    def __init__(self, **config) -> None:
        super().__init__(**config)
        self.observation_space = gym.spaces.Dict(
            {"cell": self.observation_space, "index": gym.spaces.Discrete(self.length)}
        )

    def _observation(self):
        return {"cell": super()._observation(), "index": self._cell}


class TextObservationEnv(CorridorEnv):
    """The corridor told in words: a space that does not flatten, which the algorithms refuse."""

    def __init__(self, **config) -> None:
        super().__init__(**config)
        self.observation_space = gym.spaces.Text(max_length=8)

    def _observation(self):
        return str(self._cell)


if "Corridor-v0" not in gym.registry:
    gym.register("Corridor-v0", entry_point=CorridorEnv)
