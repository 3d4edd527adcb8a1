"""Four Rooms: the grid world built for options that divide space.

Sources, point by point:

* the layout, four rooms joined by four one-cell hallways in a 13 x 13 grid whose outer cells are walls,
  104 open cells, and the four primitive moves: Sutton, Precup and Singh (1999), "Between MDPs and
  semi-MDPs", Fig. 2, as the option-critic paper (Bacon, Harb and Precup, AAAI 2017, section 5) uses it;
* a move fails with probability 1/3, and then the agent goes to one of the empty cells around it, drawn
  uniformly: the option-critic paper, section 5 ("primitive movements can fail with probability 1/3, in
  which case the agent transitions randomly to one of the empty adjacent cells"); a move into a wall leaves
  the agent where it is (Sutton et al.);
* reward 1 on entering the goal, which ends the episode, 0 on every other step; the goal in the east
  hallway at first; the start drawn uniformly from the other open cells: the option-critic paper;
* the step limit (``max_steps``, default 1000): not in either paper; a truncation, well above the 10-30
  steps a learned policy needs from any cell.

The observation is a one-hot vector over the 104 open cells, numbered row by row (a Box, so every network
here takes it; the east hallway is cell 62). Cells are given as ``[row, column]`` of the 13 x 13 grid.
"""

from __future__ import annotations

from typing import Any, ClassVar

import gymnasium as gym
import numpy as np

# '#' wall, '.' open; row 0 is the top.
LAYOUT = (
    "#############",
    "#.....#.....#",
    "#.....#.....#",
    "#...........#",
    "#.....#.....#",
    "#.....#.....#",
    "##.####.....#",
    "#.....###.###",
    "#.....#.....#",
    "#.....#.....#",
    "#...........#",
    "#.....#.....#",
    "#############",
)
OPEN = np.array([[cell == "." for cell in row] for row in LAYOUT])
HALLWAYS = ((3, 6), (6, 2), (7, 9), (10, 6))
"""The four one-cell passages between rooms: north (top rooms), west (left rooms), east (right rooms), south."""
EAST_HALLWAY = (7, 9)
ROOMS = {
    "north_west": (slice(1, 6), slice(1, 6)),
    "north_east": (slice(1, 7), slice(7, 12)),
    "south_west": (slice(7, 12), slice(1, 6)),
    "south_east": (slice(8, 12), slice(7, 12)),
}
"""Each room's rows and columns (hallways excluded)."""
SLIP_PROBABILITY = 1 / 3
MAX_STEPS = 1000
# (d_row, d_column) per action: up, down, left, right.
MOVES = np.array([[-1, 0], [1, 0], [0, -1], [0, 1]])


def open_cells() -> list[tuple[int, int]]:
    """The open cells in the observation's order (row by row)."""
    return [(int(r), int(c)) for r, c in zip(*np.nonzero(OPEN), strict=True)]


def room_of(cell: tuple[int, int]) -> str:
    """The name of the room of ``ROOMS`` that holds the open ``cell``, or ``"hallway"``."""
    for name, (rows, columns) in ROOMS.items():
        if rows.start <= cell[0] < rows.stop and columns.start <= cell[1] < columns.stop:
            return name
    return "hallway"


def expected_steps_to_goal(goal: tuple[int, int], slip_probability: float = SLIP_PROBABILITY) -> dict:
    """The least expected number of steps from each open cell to ``goal`` (0 at the goal), by value iteration
    of ``V(s) = 1 + min_a E[V(s') | s, a]`` on the env's own dynamics: what an optimal policy needs."""
    cells = open_cells()
    index = {cell: number for number, cell in enumerate(cells)}
    # transitions[a, s, s']: a move lands where it points (or stays at a wall) unless it slips to a neighbour.
    transitions = np.zeros((len(MOVES), len(cells), len(cells)))
    for cell, number in index.items():
        neighbours = FourRoomsEnv.empty_neighbours(cell)
        for action, (d_row, d_column) in enumerate(MOVES):
            target = (cell[0] + int(d_row), cell[1] + int(d_column))
            transitions[action, number, index[target] if OPEN[target] else number] += 1 - slip_probability
            for other in neighbours:
                transitions[action, number, index[other]] += slip_probability / len(neighbours)
    values = np.zeros(len(cells))
    for _ in range(10_000):
        updated = 1 + (transitions @ values).min(axis=0)
        updated[index[tuple(goal)]] = 0.0
        if np.max(np.abs(updated - values)) < 1e-10:
            break
        values = updated
    return {cell: float(values[number]) for cell, number in index.items()}


class FourRoomsEnv(gym.Env):
    """The four-rooms grid (module docstring): reach ``goal``; moves slip with ``slip_probability``.

    Config (keyword arguments):
      goal: ``[row, column]`` of the goal cell (default the east hallway, ``[7, 9]``).
      start: ``[row, column]`` of a fixed start, or None (default) for one drawn uniformly from the open cells
        other than the goal at every reset.
      slip_probability: chance that a move goes to a uniformly drawn empty neighbour instead (1/3).
      max_steps: steps before truncation (1000).
    """

    metadata: ClassVar[dict] = {"render_modes": []}

    def __init__(
        self,
        goal: tuple[int, int] | list[int] = EAST_HALLWAY,
        start: tuple[int, int] | list[int] | None = None,
        slip_probability: float = SLIP_PROBABILITY,
        max_steps: int = MAX_STEPS,
    ) -> None:
        self._cells = open_cells()
        self._index = {cell: number for number, cell in enumerate(self._cells)}
        self.goal = self._open_cell("goal", goal)
        self.start = None if start is None else self._open_cell("start", start)
        if self.start == self.goal:
            raise ValueError(f"start {list(self.start)} is the goal: the episode would be over before it began")
        if isinstance(slip_probability, bool) or not 0 <= slip_probability <= 1:
            raise ValueError(f"slip_probability must be in [0, 1] (the paper's 1/3), got {slip_probability!r}")
        if isinstance(max_steps, bool) or not isinstance(max_steps, (int, np.integer)) or max_steps < 1:
            raise ValueError(f"max_steps must be an integer >= 1, got {max_steps!r}")
        self.slip_probability = float(slip_probability)
        self.max_steps = int(max_steps)
        self.observation_space = gym.spaces.Box(0.0, 1.0, shape=(len(self._cells),), dtype=np.float32)
        self.action_space = gym.spaces.Discrete(len(MOVES))
        self._starts = [cell for cell in self._cells if cell != self.goal]
        self._agent = self._starts[0]
        self._steps = 0

    def _open_cell(self, name: str, cell) -> tuple[int, int]:
        try:
            row, column = (int(value) for value in cell)
        except (TypeError, ValueError):
            raise ValueError(f"{name} must be [row, column] of an open cell, got {cell!r}") from None
        if (row, column) not in self._index:
            raise ValueError(f"{name} {[row, column]} is not an open cell of the 13 x 13 four-rooms grid")
        return row, column

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        if self.start is None:
            self._agent = self._starts[int(self.np_random.integers(len(self._starts)))]
        else:
            self._agent = self.start
        self._steps = 0
        return self._observation(), self._info()

    def step(self, action):
        if not self.action_space.contains(action):
            raise ValueError(f"action must be in {self.action_space}, got {action!r}")
        if self.np_random.random() < self.slip_probability:
            neighbours = self.empty_neighbours(self._agent)
            self._agent = neighbours[int(self.np_random.integers(len(neighbours)))]
        else:
            target = (self._agent[0] + int(MOVES[action][0]), self._agent[1] + int(MOVES[action][1]))
            if OPEN[target]:
                self._agent = target
        self._steps += 1
        reached = self._agent == self.goal
        truncated = not reached and self._steps >= self.max_steps
        return self._observation(), float(reached), bool(reached), bool(truncated), self._info()

    @staticmethod
    def empty_neighbours(cell: tuple[int, int]) -> list[tuple[int, int]]:
        """The open cells one move away from ``cell`` (every open cell has at least two)."""
        around = [(cell[0] + int(dr), cell[1] + int(dc)) for dr, dc in MOVES]
        return [other for other in around if OPEN[other]]

    def _observation(self) -> np.ndarray:
        observation = np.zeros(len(self._cells), dtype=np.float32)
        observation[self._index[self._agent]] = 1.0
        return observation

    def _info(self) -> dict[str, Any]:
        return {"cell": self._agent, "room": room_of(self._agent), "goal": self.goal}
