"""benchmarks/observation_redraw.py: only the named parts of each observation are redrawn, the env is not."""

from __future__ import annotations

import numpy as np

from benchmarks.observation_redraw import RedrawnParts
from soc_rllib.envs import make_env

CONFIG = {"num_goals": 5, "variant": "authors"}


def paired(parts):
    """The wrapped env and an unwrapped twin reset alike, so their true observations are equal."""
    wrapped = RedrawnParts(make_env("MovingBandits-v0", CONFIG), make_env("MovingBandits-v0", CONFIG), parts, seed=99)
    return wrapped, make_env("MovingBandits-v0", CONFIG)


def test_distractors_are_redrawn_and_the_agent_goal_and_mark_are_not():
    wrapped, twin = paired(("other_goals", "noise"))
    seen, true = wrapped.reset(seed=3)[0], twin.reset(seed=3)[0]
    groups = twin.unwrapped.observation_groups(true)
    for _ in range(3):
        for part in ("agent", "true_goal", "mark"):
            np.testing.assert_array_equal(seen[groups[part]], true[groups[part]])
        for part in ("other_goals", "noise"):
            assert not np.allclose(seen[groups[part]], true[groups[part]]), part
        seen, reward, *_ = wrapped.step(1)
        true, twin_reward, *_ = twin.step(1)
        assert reward == twin_reward


def test_nothing_redrawn_is_the_env_itself():
    wrapped, twin = paired(())
    np.testing.assert_array_equal(wrapped.reset(seed=4)[0], twin.reset(seed=4)[0])
    np.testing.assert_array_equal(wrapped.step(3)[0], twin.step(3)[0])


def test_the_redrawn_true_goal_lies_where_goals_lie():
    wrapped, twin = paired(("true_goal",))
    seen, true = wrapped.reset(seed=5)[0], twin.reset(seed=5)[0]
    goal = twin.unwrapped.observation_groups(true)["true_goal"]
    assert not np.allclose(seen[goal], true[goal])
    assert np.isclose(np.linalg.norm(seen[goal] - 0.5), 175 / 400, atol=1e-6)  # on the goals' circle
