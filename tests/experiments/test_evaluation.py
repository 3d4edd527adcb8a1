"""The experiments' evaluation counts each env's first episodes, not the first episodes to end."""

from __future__ import annotations

import itertools

import gymnasium as gym
import numpy as np
import pytest
import torch
from fast_config import fast_config
from ray.rllib.algorithms.ppo import PPOConfig
from ray.tune.registry import register_env

from soc_rllib.experiments.evaluation import (
    counted_evaluation,
    episode_quotas,
    record_episode_end,
    unbiased_episode_evaluation,
)
from soc_rllib.experiments.trial_config import build_algorithm_config
from soc_rllib.experiments.trials import Trial

NUM_ENVS = 8
FAST_ENVS = 4  # sub-envs 0-3 of an EnvRunner: 2-step episodes with return 1; sub-envs 4-7: 20 steps, return 0


class FastOrSlowEnv(gym.Env):
    """Sub-env ``i`` of a vector env (creation order): always quick successes, or always slow failures."""

    observation_space = gym.spaces.Box(-1.0, 1.0, (2,), np.float32)
    action_space = gym.spaces.Discrete(2)
    created = itertools.count()

    def __init__(self) -> None:
        self.fast = next(self.created) % NUM_ENVS < FAST_ENVS
        self.steps = 0

    def reset(self, *, seed=None, options=None):
        self.steps = 0
        return np.zeros(2, np.float32), {}

    def step(self, action):
        self.steps += 1
        done = self.steps >= (2 if self.fast else 20)
        return np.zeros(2, np.float32), float(self.fast and done), done, False, {}


def fast_or_slow_algo(counted: bool, callback: bool = True, eval_envs: int | None = NUM_ENVS):
    FastOrSlowEnv.created = itertools.count()  # each EnvRunner builds its sub-envs in index order
    register_env("FastOrSlow-v0", lambda _: FastOrSlowEnv())
    config = PPOConfig().environment("FastOrSlow-v0").env_runners(num_env_runners=0, num_envs_per_env_runner=NUM_ENVS)
    if callback:
        counted_evaluation(config, 20, interval=10**9, num_envs=eval_envs)
    else:  # the counted evaluation without the callback it needs
        config.evaluation(
            evaluation_interval=10**9,
            evaluation_duration=20,
            evaluation_duration_unit="episodes",
            evaluation_num_env_runners=0,
            custom_evaluation_function=unbiased_episode_evaluation,
        )
    if not counted:  # RLlib's own: the first episodes to end
        config.evaluation(custom_evaluation_function=None)
    return config.build_algo()


def test_quotas_split_the_episodes_evenly_over_the_envs():
    assert episode_quotas(20, 8) == [3, 3, 3, 3, 2, 2, 2, 2]
    assert episode_quotas(3, 8) == [1, 1, 1, 0, 0, 0, 0, 0]
    assert sum(episode_quotas(101, 7)) == 101
    with pytest.raises(ValueError, match="at least one episode"):
        episode_quotas(0, 8)


def test_counted_evaluation_is_not_biased_towards_short_episodes(ray_session):
    # Each env's first episodes: envs 0-3 give 3 returns of 1 each, envs 4-7 two returns of 0: 12 / 20.
    algo = fast_or_slow_algo(counted=True)
    for _ in range(2):  # and again from a reset: the second evaluation counts its own episodes only
        results = algo.evaluate()["env_runners"]
        assert results["episode_return_mean"] == pytest.approx(12 / 20)
        assert results["num_episodes"] == 20
        assert results["episode_len_mean"] == pytest.approx((12 * 2 + 8 * 20) / 20)
    algo.stop()


def test_counted_evaluation_runs_one_env_per_episode_by_default(ray_session):
    # 20 envs, of which 0-3, 8-11 and 16-19 are fast: one episode each, every env's first.
    algo = fast_or_slow_algo(counted=True, eval_envs=None)
    assert algo.eval_env_runner.num_envs == 20
    results = algo.evaluate()["env_runners"]
    assert results["num_episodes"] == 20
    assert results["episode_return_mean"] == pytest.approx(12 / 20)
    assert results["episode_len_mean"] == pytest.approx((12 * 2 + 8 * 20) / 20)
    algo.stop()


def weights_after_training(evaluations_per_iteration: int, eval_envs: int | None) -> dict[str, torch.Tensor]:
    """SOC's weights after 3 iterations (sampling and learning in this process), evaluated after each."""
    algo = counted_evaluation(fast_config(), 3, interval=10**9, num_envs=eval_envs).build_algo()
    for _ in range(3):
        algo.train()
        for _ in range(evaluations_per_iteration):
            algo.evaluate()
    weights = {name: value.clone() for name, value in algo.get_module().state_dict().items()}
    algo.stop()
    return weights


def test_evaluation_leaves_the_training_weights_unchanged(ray_session):
    # The EnvRunner and the Learner draw from this process's torch generator, as the evaluation does.
    unevaluated = weights_after_training(0, eval_envs=None)
    for evaluated in (weights_after_training(1, eval_envs=None), weights_after_training(2, eval_envs=1)):
        assert evaluated.keys() == unevaluated.keys()
        for name, value in unevaluated.items():
            assert torch.equal(evaluated[name], value), name


def test_counted_evaluation_refuses_a_runner_without_its_callback(ray_session):
    algo = fast_or_slow_algo(counted=True, callback=False)
    with pytest.raises(ValueError, match="callbacks_on_episode_end"):
        algo.evaluate()
    algo.stop()


def test_rllibs_first_episodes_to_end_are_the_short_ones(ray_session):
    # The premise of the fix: without it the 20 episodes are the fast envs' successes only.
    algo = fast_or_slow_algo(counted=False)
    assert algo.evaluate()["env_runners"]["episode_return_mean"] == pytest.approx(1.0)
    algo.stop()


def test_experiment_trials_evaluate_by_counted_episodes():
    trial = Trial(
        trial_key="A2C | CartPole | seed=0",
        algorithm="A2C",
        algorithm_name="A2C",
        environment="CartPole",
        env="CartPole-v1",
        env_config={},
        env_modules=[],
        preset=None,
        seed=0,
        hyperparameters={},
        training={},
    )
    config = build_algorithm_config(trial, resources={}, eval_episodes=20)
    assert config.custom_evaluation_function is unbiased_episode_evaluation
    assert config.evaluation_config["callbacks_on_episode_end"] is record_episode_end
    assert config.evaluation_config["num_envs_per_env_runner"] == 20
