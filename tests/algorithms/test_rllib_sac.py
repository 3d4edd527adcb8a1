"""RLlib's own SAC as a reference row: its discount, preset, refusals and what its trials report."""

from __future__ import annotations

import numpy as np
import pytest

from soc_rllib import RLlibSACConfig
from soc_rllib.experiments import result_keys as keys


def test_it_takes_the_librarys_discount_and_a_presets_env_and_discount_only():
    assert RLlibSACConfig().gamma == 0.99
    config = RLlibSACConfig.from_preset("reacher-thesis")
    assert (config.env, config.gamma) == ("SparseReacher-v0", 0.95)
    assert config.actor_lr == RLlibSACConfig().actor_lr, "SAC's learning rates stay its own"


def test_a_bad_discount_is_refused_in_the_librarys_words():
    with pytest.raises(ValueError, match="gamma"):
        RLlibSACConfig().environment("Pendulum-v1").training(gamma=1.5).validate()


def test_it_trains_on_pendulum_and_logs_the_series_its_trials_report(ray_session):
    config = (
        RLlibSACConfig()
        .environment("Pendulum-v1")
        .env_runners(num_env_runners=0)
        .training(num_steps_sampled_before_learning_starts=64, train_batch_size_per_learner=32)
        .rl_module(model_config={"fcnet_hiddens": [16]})
        .debugging(seed=0)
    )
    algo = config.build_algo()
    try:
        result = {}
        while "learners" not in result:
            result = algo.train()
        logged = result["learners"]["default_policy"]
        assert set(keys.learner_metrics(config)) <= set(logged), set(keys.learner_metrics(config)) - set(logged)
        assert np.isfinite(logged["qf_loss"]) and logged["alpha_value"] > 0
    finally:
        algo.stop()
