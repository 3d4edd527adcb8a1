"""Moving Bandits (thesis 5.1): find the true goal among ``num_goals`` marked positions.

The agent moves on the unit square. Every episode the goal positions and the
identity of the true goal are redrawn from the env's seeded RNG, so a policy can
only succeed by reading the true goal's identity from the observation and
ignoring the spurious goals: this is the state abstraction the domain tests.

The defaults follow the implementation the thesis names (Igl et al.'s
``rl-msol`` movement bandits, in units of its 400 x 400 plane): the agent starts
at the centre, moves 20/400 = 0.05 per step and reaches a goal within
50/400 = 0.125; goals are uniform on the square. The thesis adds termination on
success; the true goal's identity is in the observation.
"""

from __future__ import annotations

import math
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np

# (dx, dy) per discrete action: stay, +x, -x, +y, -y.
_MOVES = np.array([[0, 0], [1, 0], [-1, 0], [0, 1], [0, -1]], dtype=np.float64)

# Random sequential placement of discs jams at about 55% coverage; staying well
# below it keeps the rejection sampler fast for every accepted configuration.
_MAX_GOAL_COVERAGE = 0.35
AGENT_STARTS = ("centre", "random")
_SAMPLER_BATCH = 256
_SAMPLER_MAX_ROUNDS = 100


class MovingBanditsEnv(gym.Env):
    """Unit-square navigation with ``num_goals`` goals, one of which pays.

    Config (all keyword arguments; thesis values in brackets):
      num_goals: marked positions per episode, >= 2 [2, 5, 25].
      max_steps: episode length before truncation [50].
      step_size: distance moved per step along an axis (0.05: from the centre
        the farthest goal is about 18 steps away, and from anywhere about 36,
        so every episode is solvable in 50).
      goal_radius: the agent reaches a goal within this distance (0.125, the
        thesis's implementation). Goals are at least ``goal_radius`` apart and
        from the agent's start, so an episode never starts solved and two goals
        are never confused.
      agent_start: "centre" (the thesis's implementation) or "random" (uniform
        on the square: a harder variant, where the distance to the goal varies more).

    Observation (float32, all in [0, 1]): agent x, y; every goal's x, y; a
    one-hot vector over goals marking the true one. Actions: Discrete(5) =
    stay, +x, -x, +y, -y. Reward 1 and ``terminated`` on reaching the true goal,
    0 otherwise; ``truncated`` after ``max_steps`` steps.
    """

    metadata: ClassVar[dict] = {"render_modes": []}

    def __init__(
        self,
        num_goals: int = 2,
        max_steps: int = 50,
        step_size: float = 0.05,
        goal_radius: float = 0.125,
        agent_start: str = "centre",
    ) -> None:
        if not isinstance(num_goals, (int, np.integer)) or num_goals < 2:
            raise ValueError(f"num_goals must be an integer >= 2 (thesis: 2, 5 or 25), got {num_goals!r}")
        if not isinstance(max_steps, (int, np.integer)) or max_steps < 1:
            raise ValueError(f"max_steps must be an integer >= 1, got {max_steps!r}")
        if not 0 < step_size <= 1:
            raise ValueError(f"step_size must be in (0, 1], got {step_size!r}")
        if not 0 < goal_radius < 0.5:
            raise ValueError(f"goal_radius must be in (0, 0.5), got {goal_radius!r}")
        if agent_start not in AGENT_STARTS:
            raise ValueError(f"agent_start must be one of {', '.join(AGENT_STARTS)}, got {agent_start!r}")
        coverage = (num_goals + 1) * math.pi * goal_radius**2 / 4
        if coverage > _MAX_GOAL_COVERAGE:
            raise ValueError(
                f"num_goals={num_goals} with goal_radius={goal_radius} does not fit on the unit square: "
                f"lower num_goals or goal_radius so that (num_goals + 1) * pi * goal_radius**2 / 4 <= "
                f"{_MAX_GOAL_COVERAGE}"
            )
        self.num_goals = int(num_goals)
        self.max_steps = int(max_steps)
        self.step_size = float(step_size)
        self.goal_radius = float(goal_radius)
        self.agent_start = agent_start

        obs_size = 2 + 3 * self.num_goals
        self.observation_space = gym.spaces.Box(0.0, 1.0, shape=(obs_size,), dtype=np.float32)
        self.action_space = gym.spaces.Discrete(len(_MOVES))

        self._agent = np.zeros(2)
        self._goals = np.zeros((self.num_goals, 2))
        self._true_goal = 0
        self._steps = 0

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        start = np.full(2, 0.5) if self.agent_start == "centre" else None
        points = self._sample_separated_points(self.num_goals + 1, first=start)
        self._agent, self._goals = points[0], points[1:]
        self._true_goal = int(self.np_random.integers(self.num_goals))
        self._steps = 0
        return self._observation(), self._info()

    def step(self, action):
        if not self.action_space.contains(action):
            raise ValueError(f"action must be in {self.action_space}, got {action!r}")
        self._agent = np.clip(self._agent + self.step_size * _MOVES[int(action)], 0.0, 1.0)
        self._steps += 1
        reached = self._distance_to_true_goal() <= self.goal_radius
        truncated = not reached and self._steps >= self.max_steps
        return self._observation(), float(reached), bool(reached), bool(truncated), self._info()

    def _sample_separated_points(self, count: int, first: np.ndarray | None = None) -> np.ndarray:
        """Draw ``count`` uniform points at least ``goal_radius`` apart (rejection sampling).

        ``first``, if given, is the first point, fixed; the others are drawn around it.
        """
        accepted: list[np.ndarray] = [] if first is None else [first]
        for _ in range(_SAMPLER_MAX_ROUNDS):
            for candidate in self.np_random.uniform(0.0, 1.0, size=(_SAMPLER_BATCH, 2)):
                if all(np.linalg.norm(candidate - p) >= self.goal_radius for p in accepted):
                    accepted.append(candidate)
                    if len(accepted) == count:
                        return np.stack(accepted)
        raise RuntimeError(f"could not place {count} points {self.goal_radius} apart")

    def _distance_to_true_goal(self) -> float:
        return float(np.linalg.norm(self._agent - self._goals[self._true_goal]))

    def _observation(self) -> np.ndarray:
        true_goal = np.zeros(self.num_goals)
        true_goal[self._true_goal] = 1.0
        return np.concatenate([self._agent, self._goals.ravel(), true_goal]).astype(np.float32)

    def _info(self) -> dict[str, Any]:
        return {"true_goal": self._true_goal, "distance_to_true_goal": self._distance_to_true_goal()}
