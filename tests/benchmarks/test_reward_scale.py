"""benchmarks/reward_scale.py: CartPole with scaled rewards keeps CartPole's episodes."""

from __future__ import annotations

import pytest

from benchmarks.reward_scale import ScaledCartPole
from soc_rllib.envs import make_env


@pytest.mark.parametrize("scale", [100.0, 0.01])
def test_the_same_episode_pays_scale_times_as_much(scale):
    plain, scaled = make_env("CartPole-v1"), make_env("benchmarks.reward_scale:ScaledCartPole", {"scale": scale})
    plain.reset(seed=3)
    scaled.reset(seed=3)
    totals, lengths = [0.0, 0.0], [0, 0]
    for action in [0, 1] * 300:
        for index, env in enumerate((plain, scaled)):
            if lengths[index] >= 0:
                _, reward, terminated, truncated, _ = env.step(action)
                totals[index] += reward
                lengths[index] += 1
                if terminated or truncated:
                    lengths[index] = -lengths[index]
    assert lengths[0] == lengths[1] < 0, "the same actions end both episodes at the same step"
    assert totals[1] == pytest.approx(scale * totals[0])


def test_a_scale_that_is_not_positive_is_refused():
    with pytest.raises(ValueError, match="scale must be > 0"):
        ScaledCartPole(scale=0)
