"""Four Rooms (soc_rllib/envs/four_rooms.py): the layout, the slip rate, the goal, and refusals."""

from __future__ import annotations

import warnings
from collections import Counter

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from soc_rllib.envs import FOUR_ROOMS, FourRoomsEnv, make_env
from soc_rllib.envs.four_rooms import HALLWAYS, OPEN, ROOMS, open_cells, room_of

UP, DOWN, LEFT, RIGHT = range(4)


def test_the_layout_has_104_open_cells_in_four_rooms_joined_by_four_hallways():
    assert OPEN.shape == (13, 13) and OPEN.sum() == 104
    assert not OPEN[0].any() and not OPEN[-1].any() and not OPEN[:, 0].any() and not OPEN[:, -1].any()
    rooms = {name: {cell for cell in open_cells() if room_of(cell) == name} for name in ROOMS}
    assert {cell for cell in open_cells() if room_of(cell) == "hallway"} == set(HALLWAYS)
    assert [len(cells) for cells in rooms.values()] == [25, 30, 25, 20]
    assert set().union(*rooms.values()) | set(HALLWAYS) == set(open_cells())
    room_at = {cell: name for name, cells in rooms.items() for cell in cells}
    joined = set()
    for hallway in HALLWAYS:
        neighbours = FourRoomsEnv.empty_neighbours(hallway)
        assert len(neighbours) == 2, "a hallway is one cell wide"
        joined.add(frozenset(room_at[cell] for cell in neighbours))
    assert joined == {
        frozenset({"north_west", "north_east"}),
        frozenset({"north_west", "south_west"}),
        frozenset({"north_east", "south_east"}),
        frozenset({"south_west", "south_east"}),
    }


def test_the_observation_is_one_hot_over_the_open_cells_and_the_east_hallway_is_cell_62():
    env = FourRoomsEnv(start=(7, 9), goal=(1, 1))
    obs, info = env.reset(seed=0)
    assert obs.shape == (104,) and obs.dtype == np.float32 and obs.sum() == 1
    assert info["cell"] == (7, 9) and int(np.argmax(obs)) == 62
    assert info["room"] == "hallway" and env.step(DOWN)[4]["room"] in ("south_east", "north_east", "hallway")


def test_a_move_goes_where_it_points_two_thirds_of_the_time_and_slips_to_a_neighbour_otherwise():
    """From (2, 2), whose four neighbours are open: right lands right with 2/3 + 1/3 * 1/4 = 3/4, each other
    neighbour with 1/12."""
    env = FourRoomsEnv(start=(2, 2), goal=(11, 11))
    landed = Counter()
    trials = 30_000
    env.reset(seed=1)
    for _ in range(trials):
        env.reset()
        _, _, _, _, info = env.step(RIGHT)
        landed[info["cell"]] += 1
    assert set(landed) == {(2, 3), (1, 2), (3, 2), (2, 1)}
    # binomial standard errors: 0.0025 for 3/4, 0.0016 for 1/12
    assert abs(landed[(2, 3)] / trials - 0.75) < 0.01
    for cell in ((1, 2), (3, 2), (2, 1)):
        assert abs(landed[cell] / trials - 1 / 12) < 0.008


def test_a_move_into_a_wall_stays_and_a_slip_never_enters_one():
    env = FourRoomsEnv(start=(1, 1), goal=(11, 11), slip_probability=0.0)
    env.reset(seed=0)
    assert env.step(UP)[4]["cell"] == (1, 1) and env.step(LEFT)[4]["cell"] == (1, 1)
    slippery = FourRoomsEnv(start=(1, 1), goal=(11, 11), slip_probability=1.0)
    slippery.reset(seed=0)
    cells = {slippery.step(UP)[4]["cell"] for _ in range(200) if slippery.reset() is not None}
    assert cells == {(1, 2), (2, 1)}


def test_the_goal_pays_1_and_ends_the_episode_and_every_other_step_pays_0():
    env = FourRoomsEnv(start=(6, 9), goal=(7, 9), slip_probability=0.0)
    env.reset(seed=0)
    _, reward, terminated, truncated, info = env.step(LEFT)
    assert info["cell"] == (6, 8) and (reward, terminated, truncated) == (0.0, False, False)
    _, reward, terminated, truncated, info = env.step(RIGHT)
    assert info["cell"] == (6, 9) and (reward, terminated, truncated) == (0.0, False, False)
    _, reward, terminated, truncated, info = env.step(DOWN)
    assert info["cell"] == (7, 9) and (reward, terminated, truncated) == (1.0, True, False)


def test_the_episode_truncates_at_max_steps():
    env = FourRoomsEnv(start=(1, 1), goal=(11, 11), slip_probability=0.0, max_steps=3)
    env.reset(seed=0)
    flags = [env.step(UP)[2:4] for _ in range(3)]
    assert flags == [(False, False), (False, False), (False, True)]


def test_starts_are_drawn_from_every_open_cell_but_the_goal():
    env = FourRoomsEnv()
    starts = Counter(env.reset(seed=seed)[1]["cell"] for seed in range(5000))
    assert (7, 9) not in starts and len(starts) == 103
    assert max(starts.values()) < 3 * min(starts.values())


@pytest.mark.parametrize(
    ("config", "message"),
    [
        ({"goal": (0, 0)}, r"goal \[0, 0\] is not an open cell"),
        ({"goal": "east"}, "goal must be"),
        ({"start": (7, 9)}, "is the goal"),
        ({"start": (6, 6)}, r"start \[6, 6\] is not an open cell"),
        ({"slip_probability": 1.5}, "slip_probability must be in"),
        ({"max_steps": 0}, "max_steps must be"),
    ],
)
def test_bad_configs_are_refused_naming_the_setting(config, message):
    with pytest.raises(ValueError, match=message):
        FourRoomsEnv(**config)


def test_it_is_registered_takes_its_env_config_and_passes_the_env_checker():
    env = make_env(FOUR_ROOMS, {"goal": [10, 10], "slip_probability": 0.5})
    assert env.unwrapped.goal == (10, 10) and env.unwrapped.slip_probability == 0.5
    with pytest.raises(ValueError, match="unknown env_config key 'colour'"):
        make_env(FOUR_ROOMS, {"colour": "red"})
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped, skip_render_check=True)
    assert not [str(w.message) for w in caught]


def test_the_optimal_expected_steps_are_the_shortest_paths_without_slips_and_longer_with_them():
    from collections import deque

    from soc_rllib.envs.four_rooms import expected_steps_to_goal

    goal = (7, 9)
    distance, queue = {goal: 0}, deque([goal])
    while queue:  # breadth-first search over moves, the shortest path without slips
        cell = queue.popleft()
        for other in FourRoomsEnv.empty_neighbours(cell):
            if other not in distance:
                distance[other] = distance[cell] + 1
                queue.append(other)
    exact = expected_steps_to_goal(goal, slip_probability=0.0)
    assert exact == {cell: float(steps) for cell, steps in distance.items()}
    slippery = expected_steps_to_goal(goal)
    assert slippery[goal] == 0.0
    assert all(slippery[cell] > exact[cell] for cell in exact if cell != goal)
    assert 1.0 < slippery[(6, 9)] < 2.0, "one step from the hallway: it lands at once with probability >= 2/3"
