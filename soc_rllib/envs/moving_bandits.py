"""Moving Bandits (thesis 5.1): reach the true goal among ``num_goals`` marked positions.

Two readings of the task, as named variants (``variant``):

``"redrawn"`` (the default): the thesis's text read literally. Every episode the
goal positions and the identity of the true goal are redrawn from the env's
seeded RNG and the true goal is marked by a one-hot vector, so a policy must
bind the mark to one of the coordinate pairs. Units follow the implementation
the thesis names (Igl et al.'s ``rl-msol`` movement bandits, a 400 x 400
plane): the agent starts at the centre, moves 20/400 = 0.05 per step and reaches
a goal within 50/400 = 0.125; goals are uniform on the unit square.

``"authors"``: the task of the authors' public code (``cradol/cradol``,
``gym_env/movement_bandits.py``, run with ``config/moving_bandit.yaml``). The
goals lie on a circle of radius 175/400 around the start (the centre), at
uniform angles; the paying goal is always goal 0; the observation carries the
scalar index of the true goal (always 0) and 10 uniform noise values drawn at
each reset. The plane has no border. The other goals and the noise sit at
fixed places of the observation: distractors a state abstraction can learn to
ignore. Their code places 2 goals; 5 and 25 goals are the same loop with more
goals, an inference from the thesis's Fig. 5-7. Departures: the noise comes from
the env's seeded RNG (theirs from numpy's global one) and the 50-step limit is
a truncation (their trainer bootstraps it as well).
"""

from __future__ import annotations

import math
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np

# (dx, dy) per discrete action: stay, +x, -x, +y, -y.
_MOVES = np.array([[0, 0], [1, 0], [-1, 0], [0, 1], [0, -1]], dtype=np.float64)

VARIANTS = ("redrawn", "authors")
AGENT_STARTS = ("centre", "random")
_CENTRE = np.full(2, 0.5)

# The authors' task: goals 175/400 from the centre, 10 noise features, the true goal's index.
AUTHORS_GOAL_DISTANCE = 175 / 400
AUTHORS_NOISE_FEATURES = 10
AUTHORS_TRUE_GOAL = 0

# Random sequential placement of discs jams at about 55% coverage; staying well
# below it keeps the rejection sampler fast for every accepted configuration.
_MAX_GOAL_COVERAGE = 0.35
_SAMPLER_BATCH = 256
_SAMPLER_MAX_ROUNDS = 100


class MovingBanditsEnv(gym.Env):
    """2-D navigation with ``num_goals`` goals, one of which pays.

    Config (all keyword arguments; thesis values in brackets):
      num_goals: marked positions per episode, >= 2 [2, 5, 25].
      variant: "redrawn" or "authors" (module docstring).
      max_steps: episode length before truncation [50].
      step_size: distance moved per step along an axis (0.05: from the centre
        the farthest goal is about 18 steps away, and from anywhere about 36,
        so every episode is solvable in 50).
      goal_radius: the agent reaches a goal within this distance (0.125, both
        implementations). In "redrawn", goals are at least ``goal_radius`` apart
        and from the agent's start, so an episode never starts solved and two
        goals are never confused. "authors" places goals independently, as its
        code does: only goal 0 pays, so goals that overlap confuse nothing (and
        25 goals this far apart do not fit on its circle).
      agent_start: "redrawn" only: "centre" (the thesis's implementation) or
        "random" (uniform on the square: the distance to the goal varies more).

    Observation (float32): agent x, y; every goal's x, y; then in "redrawn" a
    one-hot vector over goals marking the true one (all in [0, 1]; the agent is
    kept on the unit square), in "authors" the true goal's index and the noise
    (the agent walks the open plane). Actions: Discrete(5) = stay, +x, -x, +y,
    -y. Reward 1 and ``terminated`` on reaching the true goal, 0 otherwise;
    ``truncated`` after ``max_steps`` steps.
    """

    metadata: ClassVar[dict] = {"render_modes": []}

    def __init__(
        self,
        num_goals: int = 2,
        variant: str = "redrawn",
        max_steps: int = 50,
        step_size: float = 0.05,
        goal_radius: float = 0.125,
        agent_start: str = "centre",
    ) -> None:
        if not isinstance(num_goals, (int, np.integer)) or num_goals < 2:
            raise ValueError(f"num_goals must be an integer >= 2 (thesis: 2, 5 or 25), got {num_goals!r}")
        if variant not in VARIANTS:
            raise ValueError(f"variant must be one of {', '.join(VARIANTS)}, got {variant!r}")
        if not isinstance(max_steps, (int, np.integer)) or max_steps < 1:
            raise ValueError(f"max_steps must be an integer >= 1, got {max_steps!r}")
        if not 0 < step_size <= 1:
            raise ValueError(f"step_size must be in (0, 1], got {step_size!r}")
        if not 0 < goal_radius < 0.5:
            raise ValueError(f"goal_radius must be in (0, 0.5), got {goal_radius!r}")
        if agent_start not in AGENT_STARTS:
            raise ValueError(f"agent_start must be one of {', '.join(AGENT_STARTS)}, got {agent_start!r}")
        if variant == "authors" and agent_start != "centre":
            raise ValueError("variant 'authors' starts at the centre of its goal circle; agent_start must be 'centre'")
        coverage = (num_goals + 1) * math.pi * goal_radius**2 / 4
        if variant == "redrawn" and coverage > _MAX_GOAL_COVERAGE:
            raise ValueError(
                f"num_goals={num_goals} with goal_radius={goal_radius} does not fit on the unit square: "
                f"lower num_goals or goal_radius so that (num_goals + 1) * pi * goal_radius**2 / 4 <= "
                f"{_MAX_GOAL_COVERAGE}"
            )
        self.num_goals = int(num_goals)
        self.variant = variant
        self.max_steps = int(max_steps)
        self.step_size = float(step_size)
        self.goal_radius = float(goal_radius)
        self.agent_start = agent_start

        self.observation_space = self._make_observation_space()
        self.action_space = gym.spaces.Discrete(len(_MOVES))

        self._agent = np.zeros(2)
        self._goals = np.zeros((self.num_goals, 2))
        self._true_goal = 0
        self._noise = np.zeros(AUTHORS_NOISE_FEATURES)
        self._steps = 0

    def _make_observation_space(self) -> gym.spaces.Box:
        if self.variant == "redrawn":
            return gym.spaces.Box(0.0, 1.0, shape=(2 + 3 * self.num_goals,), dtype=np.float32)
        reach = self.max_steps * self.step_size  # the farthest the agent can walk from the centre
        low = np.concatenate(
            [
                np.full(2, 0.5 - reach),
                np.full(2 * self.num_goals, 0.5 - AUTHORS_GOAL_DISTANCE),
                [0.0],
                np.zeros(AUTHORS_NOISE_FEATURES),
            ]
        )
        high = np.concatenate(
            [
                np.full(2, 0.5 + reach),
                np.full(2 * self.num_goals, 0.5 + AUTHORS_GOAL_DISTANCE),
                [self.num_goals - 1],
                np.ones(AUTHORS_NOISE_FEATURES),
            ]
        )
        return gym.spaces.Box(low.astype(np.float32), high.astype(np.float32), dtype=np.float32)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        if self.variant == "authors":
            angles = self.np_random.uniform(0.0, 2 * math.pi, size=self.num_goals)
            self._agent = _CENTRE.copy()
            self._goals = _CENTRE + AUTHORS_GOAL_DISTANCE * np.stack([np.cos(angles), np.sin(angles)], axis=1)
            self._true_goal = AUTHORS_TRUE_GOAL
            self._noise = self.np_random.uniform(0.0, 1.0, size=AUTHORS_NOISE_FEATURES)
        else:
            start = _CENTRE.copy() if self.agent_start == "centre" else None
            points = self._sample_separated_points(self.num_goals + 1, first=start)
            self._agent, self._goals = points[0], points[1:]
            self._true_goal = int(self.np_random.integers(self.num_goals))
        self._steps = 0
        return self._observation(), self._info()

    def step(self, action):
        if not self.action_space.contains(action):
            raise ValueError(f"action must be in {self.action_space}, got {action!r}")
        self._agent = self._agent + self.step_size * _MOVES[int(action)]
        if self.variant == "redrawn":
            self._agent = np.clip(self._agent, 0.0, 1.0)
        self._steps += 1
        reached = self._reached_true_goal()
        truncated = not reached and self._steps >= self.max_steps
        return self._observation(), float(reached), bool(reached), bool(truncated), self._info()

    def _reached_true_goal(self) -> bool:
        # The authors' test is strict (squared distance < 50**2 of 400**2); the redrawn variant's includes the rim.
        distance = self._distance_to_true_goal()
        return distance < self.goal_radius if self.variant == "authors" else distance <= self.goal_radius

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
        if self.variant == "authors":
            marker = np.concatenate([[float(self._true_goal)], self._noise])
        else:
            marker = np.zeros(self.num_goals)
            marker[self._true_goal] = 1.0
        return np.concatenate([self._agent, self._goals.ravel(), marker]).astype(np.float32)

    @staticmethod
    def token_groups(num_goals: int = 2, variant: str = "redrawn") -> tuple[tuple[int, ...], ...]:
        """The observation's parts at fixed places, one token each: agent, every goal, then the mark (redrawn:
        the one-hot vector; authors: the true goal's index) and, for "authors", the noise.

        Unlike ``observation_groups`` it does not read which goal is the true one, so it is the same for every
        observation: the layout a mechanism's attention can learn to pick parts from.
        """
        goals = [(2 + 2 * goal, 3 + 2 * goal) for goal in range(num_goals)]
        mark_start = 2 + 2 * num_goals
        if variant == "authors":
            tail = [(mark_start,), tuple(range(mark_start + 1, mark_start + 1 + AUTHORS_NOISE_FEATURES))]
        else:
            tail = [tuple(range(mark_start, mark_start + num_goals))]
        return ((0, 1), *goals, *tail)

    def observation_groups(self, observation: np.ndarray) -> dict[str, np.ndarray]:
        """The feature indices of each part of ``observation``: agent, true goal, other goals, mark, noise.

        The true goal is read from the observation's mark, so this holds for any recorded step.
        """
        goals = 2 + np.arange(2 * self.num_goals).reshape(self.num_goals, 2)
        mark_start = 2 + 2 * self.num_goals
        if self.variant == "authors":
            true_goal = round(float(observation[mark_start]))
            marker, noise = np.array([mark_start]), mark_start + 1 + np.arange(AUTHORS_NOISE_FEATURES)
        else:
            marker = mark_start + np.arange(self.num_goals)
            true_goal, noise = int(np.argmax(observation[marker])), np.array([], dtype=int)
        groups = {
            "agent": np.array([0, 1]),
            "true_goal": goals[true_goal],
            "other_goals": np.delete(goals, true_goal, axis=0).ravel(),
            "mark": marker,
        }
        return {**groups, "noise": noise} if len(noise) else groups

    def _info(self) -> dict[str, Any]:
        return {"true_goal": self._true_goal, "distance_to_true_goal": self._distance_to_true_goal()}
