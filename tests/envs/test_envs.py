"""Semantics of the thesis environments, independent of RLlib."""

from __future__ import annotations

import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from soc_rllib.envs import (
    MOVING_BANDITS,
    SPARSE_REACHER,
    THESIS_MINIGRID,
    MovingBanditsEnv,
    SparseReacherEnv,
    allowed_config_keys,
    check_env_name,
    check_spaces,
    env_names,
    make_env,
)

ALL_THESIS_ENVS = [*THESIS_MINIGRID, MOVING_BANDITS, SPARSE_REACHER]


# Warnings the checker gives for choices we make on purpose: Reacher's joint
# velocities are unbounded, and we check the env as RLlib builds it (wrapped).
EXPECTED_CHECKER_WARNINGS = (
    "is different from the unwrapped version",
    "minimum value is -infinity",
    "maximum value is infinity",
)


def _check_env_strictly(env: gym.Env) -> None:
    """gymnasium's checker, with every warning it raises (bar the expected ones) a failure."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env, skip_render_check=True)
    unexpected = [str(w.message) for w in caught if not any(e in str(w.message) for e in EXPECTED_CHECKER_WARNINGS)]
    assert not unexpected


@pytest.mark.parametrize("name", ALL_THESIS_ENVS)
def test_gymnasium_env_checker_passes(name):
    env = make_env(name)
    _check_env_strictly(env)
    if name in (MOVING_BANDITS, SPARSE_REACHER):
        _check_env_strictly(env.unwrapped)


@pytest.mark.parametrize("num_goals", [2, 5, 25])
def test_moving_bandits_passes_env_checker_for_thesis_goal_counts(num_goals):
    _check_env_strictly(make_env(MOVING_BANDITS, {"num_goals": num_goals}))


@pytest.mark.parametrize("name", [*THESIS_MINIGRID, "MiniGrid-Empty-5x5-v0"])
def test_minigrid_observation_is_uint8_partial_view(name):
    env = make_env(name)
    assert env.observation_space == gym.spaces.Box(0, 255, (7, 7, 3), np.uint8)
    obs, _ = env.reset(seed=0)
    assert obs.dtype == np.uint8 and obs.shape == (7, 7, 3)
    obs, *_ = env.step(env.action_space.sample())
    assert obs.dtype == np.uint8 and obs.shape == (7, 7, 3)


def test_minigrid_max_steps_is_configurable():
    env = make_env("MiniGrid-Empty-5x5-v0", {"max_steps": 3})
    env.reset(seed=0)
    truncations = [env.step(0)[3] for _ in range(3)]  # turning left never reaches the goal
    assert truncations == [False, False, True]


def _step_towards(env: MovingBanditsEnv, target: np.ndarray) -> int:
    """The greedy action that moves the agent towards ``target``."""
    dx, dy = target - env._agent
    if abs(dx) >= abs(dy):
        return 1 if dx > 0 else 2
    return 3 if dy > 0 else 4


def test_moving_bandits_rewards_and_terminates_only_at_the_true_goal():
    env = MovingBanditsEnv(num_goals=5)
    obs, info = env.reset(seed=3)
    true_goal = info["true_goal"]
    goals = obs[2:12].reshape(5, 2)
    assert obs[12 + true_goal] == 1.0 and obs[12:].sum() == 1.0
    np.testing.assert_allclose(obs[:2], env._agent, atol=1e-6)

    spurious = next(g for g in range(5) if g != true_goal)
    for _ in range(60):  # walk to a spurious goal: no reward, no termination there
        if np.linalg.norm(env._agent - goals[spurious]) <= env.step_size / 2:
            break
        _, reward, terminated, truncated, _ = env.step(_step_towards(env, goals[spurious]))
        assert (reward, terminated) == (0.0, False) or np.linalg.norm(env._agent - goals[true_goal]) <= env.goal_radius
        if terminated or truncated:
            break

    env.reset(seed=3)
    rewards, terminated = [], False
    while not terminated:
        _, reward, terminated, truncated, info = env.step(_step_towards(env, goals[true_goal]))
        rewards.append(reward)
        assert not truncated
    assert rewards[-1] == 1.0 and sum(rewards) == 1.0
    assert info["distance_to_true_goal"] <= env.goal_radius


def test_moving_bandits_spurious_goal_pays_nothing():
    env = MovingBanditsEnv(num_goals=2)
    env.reset(seed=0)
    env._agent = env._goals[1 - env._true_goal].copy()
    env._goals[env._true_goal] = np.clip(env._agent + 0.4, 0.0, 1.0)  # true goal far away
    _, reward, terminated, _, _ = env.step(0)
    assert (reward, terminated) == (0.0, False)


def test_moving_bandits_truncates_at_the_step_limit():
    env = MovingBanditsEnv(num_goals=2, max_steps=7)
    env.reset(seed=0)
    env._goals[:] = 1.0 - np.round(env._agent)  # both goals at the opposite corner: unreachable while staying
    results = [env.step(0) for _ in range(7)]
    assert [r[3] for r in results] == [False] * 6 + [True]
    assert all(r[1] == 0.0 and not r[2] for r in results)


def test_moving_bandits_redraws_goals_across_seeds_and_episodes_and_repeats_for_one_seed():
    env = MovingBanditsEnv(num_goals=5)
    first, _ = env.reset(seed=11)
    second, _ = env.reset()  # next episode from the same RNG stream
    other_seed, _ = env.reset(seed=12)
    again, _ = MovingBanditsEnv(num_goals=5).reset(seed=11)
    assert not np.allclose(first[2:], second[2:])
    assert not np.allclose(first[2:], other_seed[2:])
    np.testing.assert_array_equal(first, again)
    true_goals = {MovingBanditsEnv(num_goals=5).reset(seed=s)[1]["true_goal"] for s in range(30)}
    assert len(true_goals) > 1


@pytest.mark.parametrize("agent_start", ["centre", "random"])
def test_moving_bandits_goals_are_separated_from_each_other_and_the_start(agent_start):
    env = MovingBanditsEnv(num_goals=25, agent_start=agent_start)
    for seed in range(5):
        env.reset(seed=seed)
        points = np.vstack([env._agent, env._goals])
        distances = np.linalg.norm(points[:, None] - points[None], axis=-1)
        assert distances[~np.eye(len(points), dtype=bool)].min() >= env.goal_radius


def test_moving_bandits_starts_at_the_centre_as_the_thesis_implementation_unless_asked():
    """rl-msol (the thesis's source): start (200, 200) of 400, success within 50, steps of 20."""
    env = MovingBanditsEnv(num_goals=5)
    assert (env.goal_radius, env.step_size) == (0.125, 0.05)
    starts = [env.reset(seed=seed)[0][:2] for seed in range(5)]
    np.testing.assert_array_equal(np.stack(starts), np.full((5, 2), 0.5, dtype=np.float32))
    random_starts = np.stack([MovingBanditsEnv(agent_start="random").reset(seed=s)[0][:2] for s in range(5)])
    assert len({tuple(p) for p in random_starts}) == 5
    with pytest.raises(ValueError, match="agent_start must be one of centre, random"):
        MovingBanditsEnv(agent_start="corner")


def _authors(num_goals: int = 2, **config) -> MovingBanditsEnv:
    return MovingBanditsEnv(num_goals=num_goals, variant="authors", **config)


@pytest.mark.parametrize("num_goals", [2, 5, 25])
def test_authors_moving_bandits_observation_layout(num_goals):
    """cradol's movement_bandits.py: agent, goals on a 175/400 circle around it, the index 0, 10 noise values."""
    env = _authors(num_goals)
    obs, info = env.reset(seed=4)
    assert obs.shape == env.observation_space.shape == (2 + 2 * num_goals + 1 + 10,)
    np.testing.assert_array_equal(obs[:2], [0.5, 0.5])
    goals = obs[2 : 2 + 2 * num_goals].reshape(num_goals, 2)
    np.testing.assert_allclose(np.linalg.norm(goals - 0.5, axis=1), 175 / 400, atol=1e-6)
    assert obs[2 + 2 * num_goals] == 0.0 and info["true_goal"] == 0
    noise = obs[-10:]
    assert ((noise >= 0) & (noise < 1)).all() and len(set(noise.tolist())) == 10
    for action in (1, 3, 0, 2, 4):  # the goals and the noise stay put within an episode; the agent moves
        moved, *_ = env.step(action)
        np.testing.assert_array_equal(moved[2:], obs[2:])
    np.testing.assert_allclose(moved[:2], [0.5, 0.5], atol=1e-6)
    next_episode, _ = env.reset()
    assert not np.allclose(next_episode[2 : 2 + 2 * num_goals].reshape(num_goals, 2), goals)
    assert not np.allclose(next_episode[-10:], noise)
    np.testing.assert_array_equal(_authors(num_goals).reset(seed=4)[0], obs)


@pytest.mark.parametrize("num_goals", [2, 5, 25])
def test_authors_moving_bandits_passes_env_checker(num_goals):
    _check_env_strictly(make_env(MOVING_BANDITS, {"num_goals": num_goals, "variant": "authors"}))


def test_authors_moving_bandits_pays_at_goal_zero_only_and_strictly_inside_the_radius():
    env = _authors(5)
    env.reset(seed=0)
    env._agent = env._goals[3].copy()
    env._goals[0] = env._goals[3] + 0.3  # goal 0 far away: a spurious goal pays nothing
    assert env.step(0)[1:4] == (0.0, False, False)
    env._agent = env._goals[0] + np.array([0.125, 0.0])  # on the rim: not reached (their test is distance < 50)
    assert env.step(0)[1:4] == (0.0, False, False)
    env._agent = env._goals[0] + np.array([0.125 - 1e-9, 0.0])
    assert env.step(0)[1:4] == (1.0, True, False)

    env.reset(seed=1)
    rewards, terminated, truncated = [], False, False
    while not (terminated or truncated):
        _, reward, terminated, truncated, info = env.step(_step_towards(env, env._goals[0]))
        rewards.append(reward)
    assert terminated and not truncated and rewards == [0.0] * (len(rewards) - 1) + [1.0]
    assert len(rewards) <= 12  # about 0.44 / 0.05 steps along the two axes, less the radius
    assert info["distance_to_true_goal"] < 0.125


def test_authors_moving_bandits_has_no_border_and_truncates_at_the_step_limit():
    env = _authors(2, max_steps=30)
    env.reset(seed=2)
    env._goals[0] = [0.5, 0.5 - 175 / 400]  # below the start: never on the way of +x
    results = [env.step(1) for _ in range(30)]  # always +x: out past the unit square
    assert [r[3] for r in results] == [False] * 29 + [True]
    assert all(r[1] == 0.0 and not r[2] for r in results)
    np.testing.assert_allclose(results[-1][0][0], 0.5 + 30 * 0.05, atol=1e-5)
    assert env.observation_space.contains(results[-1][0])


def test_authors_moving_bandits_refuses_a_random_start():
    with pytest.raises(ValueError, match="variant 'authors' starts at the centre"):
        _authors(agent_start="random")
    with pytest.raises(ValueError, match="variant must be one of redrawn, authors"):
        MovingBanditsEnv(variant="fixed")


def _place_target_near_fingertip(env: SparseReacherEnv, offset: float) -> None:
    """Put the target ``offset`` away from the fingertip, with the arm at rest."""
    qpos, qvel = env.data.qpos.copy(), np.zeros_like(env.data.qvel)
    env.set_state(qpos, qvel)
    fingertip = env.get_body_com("fingertip")[:2].copy()
    qpos[2:] = fingertip + np.array([offset, 0.0])
    env.set_state(qpos, qvel)


@pytest.mark.parametrize("offset_in_tolerances, rewarded", [(0.5, True), (2.0, False), (5.0, False)])
def test_sparse_reacher_rewards_and_terminates_within_tolerance_only(offset_in_tolerances, rewarded):
    env = make_env(SPARSE_REACHER, {"tolerance": 0.03})
    env.reset(seed=0)
    _place_target_near_fingertip(env.unwrapped, offset_in_tolerances * 0.03)
    obs, reward, terminated, truncated, info = env.step(np.zeros(2, dtype=np.float32))
    assert obs.dtype == np.float32
    assert reward == (1.0 if rewarded else 0.0)
    assert terminated is rewarded and truncated is False
    assert (info["distance"] <= 0.03) is rewarded


def test_sparse_reacher_truncates_after_50_steps_without_success():
    env = make_env(SPARSE_REACHER, {"tolerance": 1e-6})
    env.reset(seed=0)
    flags = [env.step(np.zeros(2, dtype=np.float32))[2:4] for _ in range(50)]
    assert flags[-1] == (False, True) and all(f == (False, False) for f in flags[:-1])


def test_every_minigrid_id_and_our_envs_are_listed():
    names = env_names()
    assert names[: len(ALL_THESIS_ENVS)] == ALL_THESIS_ENVS
    assert {"MiniGrid-Empty-5x5-v0", "MiniGrid-KeyCorridorS3R1-v0"} <= set(names)
    assert len(names) == len(set(names))


@pytest.mark.parametrize(
    "name, env_config, expected",
    [
        (MOVING_BANDITS, {"num_goal": 5}, "'num_goal'.*allowed keys: num_goals, max_steps"),
        (MOVING_BANDITS, {"num_goals": 1}, "num_goals must be an integer >= 2"),
        (MOVING_BANDITS, {"num_goals": 2.5}, "num_goals must be an integer >= 2"),
        (MOVING_BANDITS, {"num_goals": 200}, "num_goals=200 with goal_radius=0.125 does not fit"),
        (MOVING_BANDITS, {"goal_radius": -0.1}, "goal_radius must be in"),
        (MOVING_BANDITS, {"step_size": 0}, "step_size must be in"),
        (MOVING_BANDITS, {"max_steps": 0}, "'max_steps'.*integer >= 1"),
        (SPARSE_REACHER, {"tolerance": -0.01}, "tolerance must be > 0"),
        (SPARSE_REACHER, {"tolerence": 0.01}, "'tolerence'.*allowed keys: tolerance, max_steps"),
        ("MiniGrid-DoorKey-6x6-v0", {"size": 8}, "'size'.*allowed keys: max_steps, render_mode"),
        ("MiniGrid-DoorKey-6x6-v0", {"max_steps": "10"}, "'max_steps'.*integer >= 1"),
    ],
)
def test_bad_env_config_raises_value_error_naming_the_key(name, env_config, expected):
    with pytest.raises(ValueError, match=expected):
        make_env(name, env_config)


@pytest.mark.parametrize("name", ["CartPol-v1", "MiniGrid-DoesNotExist-v0", "MovingBandit-v0"])
def test_unknown_env_name_raises_value_error_listing_allowed_names(name):
    with pytest.raises(ValueError, match=rf"unknown environment '{name}'; allowed: MiniGrid-Empty-Random-6x6-v0"):
        check_env_name(name)
    with pytest.raises(ValueError, match="unknown environment"):
        make_env(name)


def test_gym_make_works_after_import():
    env = gym.make(MOVING_BANDITS, num_goals=5)
    assert env.observation_space.shape == (17,)
    env = gym.make(SPARSE_REACHER)
    assert env.spec.max_episode_steps == 50


def test_a_gymnasium_id_and_a_users_env_build_with_their_own_env_config(monkeypatch):
    monkeypatch.delitem(gym.registry, "Corridor-v0", raising=False)  # as if its module were not imported yet
    monkeypatch.delitem(sys.modules, "corridor_env", raising=False)
    cartpole = make_env("CartPole-v1")
    assert cartpole.action_space == gym.spaces.Discrete(2)
    check_spaces(cartpole, "CartPole-v1")
    with pytest.raises(ValueError, match="unknown environment 'Corridor-v0'"):
        check_env_name("Corridor-v0")  # gymnasium knows it only once its module is imported
    corridor = make_env("Corridor-v0", {"length": 6}, modules=["corridor_env"])
    assert corridor.observation_space.shape == (6,)
    by_class = make_env("corridor_env:CorridorEnv", {"length": 3})
    assert by_class.observation_space.shape == (3,) and allowed_config_keys("corridor_env:CorridorEnv") is None


@pytest.mark.parametrize(
    "name, modules, expected",
    [
        ("Corridor-v0", ["no_such_module"], "cannot import module 'no_such_module': No module named"),
        ("no_such_module:Env", [], "cannot import module 'no_such_module'"),
        ("corridor_env:Nothing", [], "module 'corridor_env' has no 'Nothing'"),
    ],
)
def test_unimportable_modules_and_entry_points_are_named(name, modules, expected):
    with pytest.raises(ValueError, match=expected):
        check_env_name(name, modules)


def test_spaces_the_networks_cannot_take_are_refused_naming_the_space():
    env = make_env("corridor_env:TextObservationEnv")
    with pytest.raises(ValueError, match=r"observation space Text\(.*is not supported: give a Box, a Discrete"):
        check_spaces(env, "corridor_env:TextObservationEnv")
    check_spaces(make_env("corridor_env:DictObservationEnv"), "corridor_env:DictObservationEnv")  # it flattens
    cartpole = make_env("CartPole-v1")
    cartpole.action_space = gym.spaces.MultiDiscrete([2, 3])
    with pytest.raises(ValueError, match=r"action space MultiDiscrete\(\[2 3\]\) is not supported"):
        check_spaces(cartpole, "CartPole-v1")
