"""``normalize_rewards``: the running scale of the discounted returns, and the Learner's batch divided by it."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest
from fast_config import fast_config
from ray.rllib.core.columns import Columns

from soc_rllib import SOCConfig
from soc_rllib.algorithms.soc.columns import REWARD_SCALE
from soc_rllib.algorithms.soc.return_scale import ReturnScale
from soc_rllib.experiments.result_keys import trial_keys


@dataclass
class Fragment:
    """What ReturnScale reads of a SingleAgentEpisode fragment."""

    id_: str
    rewards: list[float]
    is_done: bool

    def get_rewards(self) -> list[float]:
        return self.rewards


def test_the_running_return_carries_across_an_episodes_fragments_and_restarts_after_its_end():
    scale = ReturnScale(gamma=0.5)
    scale.update([Fragment("a", [1.0, 2.0], False), Fragment("b", [0.0, 4.0], True)])
    scale.update([Fragment("a", [3.0], True)])
    scale.update([Fragment("a", [8.0], True)])  # a finished id is not carried on
    # a: 1, 2 + 0.5 * 1 = 2.5, then 3 + 0.5 * 2.5 = 4.25; b: 0, 4 + 0 = 4; the last: 8.
    returns = np.array([1.0, 2.5, 0.0, 4.0, 4.25, 8.0])
    assert scale.count == 6
    assert scale.mean == pytest.approx(returns.mean())
    assert scale.scale == pytest.approx(returns.std())


def test_the_statistics_merged_batch_by_batch_equal_those_of_all_returns_at_once():
    rng = np.random.default_rng(0)
    fragments = [Fragment(str(i), list(rng.normal(3.0, 10.0, size=rng.integers(1, 30))), True) for i in range(40)]
    gamma = 0.9
    merged = ReturnScale(gamma)
    for start in range(0, 40, 7):
        merged.update(fragments[start : start + 7])
    every_return = []
    for fragment in fragments:
        running = 0.0
        for reward in fragment.rewards:
            running = reward + gamma * running
            every_return.append(running)
    assert merged.scale == pytest.approx(np.std(every_return), rel=1e-9)


def test_the_scale_is_one_until_two_returns_differ():
    scale = ReturnScale(gamma=0.99)
    assert scale.scale == 1.0
    scale.update([Fragment("a", [0.0] * 50, True)])  # a sparse-reward env before its first reward
    assert scale.scale == 1.0
    scale.update([Fragment("b", [0.0, 0.0, 1.0], True)])
    assert 0.0 < scale.scale < 1.0


def test_the_state_round_trips_without_the_open_episodes():
    scale = ReturnScale(gamma=0.9)
    scale.update([Fragment("a", [1.0, 5.0], False), Fragment("b", [2.0], True)])
    restored = ReturnScale(gamma=0.9)
    restored.set_state(scale.get_state())
    assert restored.scale == scale.scale and restored.count == scale.count
    restored.update([Fragment("a", [1.0], True)])  # a restored trial's envs start new episodes
    scale.update([Fragment("c", [1.0], True)])
    assert restored.scale == pytest.approx(scale.scale)


@pytest.mark.parametrize("value", ["yes", 1])
def test_validate_refuses_a_setting_that_is_not_a_bool(value):
    with pytest.raises(ValueError, match="normalize_rewards"):
        fast_config(normalize_rewards=value).validate()


def test_trials_report_the_scale_only_when_rewards_are_normalized():
    assert REWARD_SCALE in trial_keys(SOCConfig().training(normalize_rewards=True))
    assert REWARD_SCALE not in trial_keys(SOCConfig())


def test_the_learner_trains_on_the_replayed_rewards_divided_by_the_latest_scale(ray_session, tmp_path):
    # SOC's training_step serves OC and SAC too: one of them is enough here.
    algo = fast_config(SOCConfig, env="CartPole-v1", normalize_rewards=True).build_algo()
    sampled, trained = [], []
    sample_sequences, update = algo.local_replay_buffer.sample_sequences, algo.learner_group.update

    def recording_sample(**kwargs):
        sequences = sample_sequences(**kwargs)
        sampled.append((sequences[Columns.REWARDS].copy(), algo._return_scale.scale))
        return sequences

    def recording_update(*, batch, **kwargs):
        trained.append(np.asarray(next(iter(batch.policy_batches.values()))[Columns.REWARDS]).copy())
        return update(batch=batch, **kwargs)

    algo.local_replay_buffer.sample_sequences = recording_sample
    algo.learner_group.update = recording_update
    try:
        for _ in range(3):
            result = algo.train()
        assert trained and len(trained) == len(sampled)
        for (raw, scale), batch_rewards in zip(sampled, trained):
            np.testing.assert_allclose(batch_rewards, raw / scale, rtol=1e-6)
        # CartPole pays 1 per step, so its running returns spread and the scale leaves 1.
        assert result[REWARD_SCALE] == pytest.approx(algo._return_scale.scale) and result[REWARD_SCALE] > 1.0
        restored = type(algo).from_checkpoint(algo.save_to_path(tmp_path / "algo"))
        try:
            assert restored._return_scale.get_state() == algo._return_scale.get_state()
        finally:
            restored.stop()
    finally:
        algo.stop()
