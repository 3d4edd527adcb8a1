"""benchmarks/env_stats.py: the scripted Moving Bandits policies that bracket a learning curve there."""

from __future__ import annotations

import pytest

from benchmarks import env_stats


@pytest.mark.parametrize("variant", ["redrawn", "authors"])
@pytest.mark.parametrize("num_goals", [2, 5, 25])
def test_walking_to_the_marked_goal_solves_every_episode(num_goals, variant):
    # Reads the true goal from the observation's mark: a wrong slice of it would miss episodes.
    assert env_stats.scripted_moving_bandits_return(num_goals, True, episodes=30, variant=variant) == 1.0


def test_a_blind_tour_of_the_authors_circle_misses_only_some_of_twenty_five_goals():
    # Nearest-first walks round the circle: 2 goals always, 25 often but not always within 50 steps.
    few = env_stats.scripted_moving_bandits_return(2, read_identity=False, episodes=30, variant="authors")
    many = env_stats.scripted_moving_bandits_return(25, read_identity=False, episodes=30, variant="authors")
    assert few == 1.0 and 0.0 < many < 1.0


def test_a_tour_blind_to_the_identity_solves_two_goals_but_not_all_of_twenty_five():
    assert env_stats.scripted_moving_bandits_return(2, read_identity=False, episodes=30) == 1.0
    many = env_stats.scripted_moving_bandits_return(25, read_identity=False, episodes=30)
    assert 0.0 < many < 1.0  # 50 steps are too few to visit 25 goals, and the true one is among them at random


def test_the_step_closes_the_larger_axis_gap():
    agent = env_stats.np.array([0.5, 0.5])
    assert env_stats._step_towards(agent, env_stats.np.array([0.9, 0.6])) == 1  # +x
    assert env_stats._step_towards(agent, env_stats.np.array([0.4, 0.1])) == 4  # -y
