"""The SAC and PPO baseline rows: recurrent SAC through SOC's code path, RLlib's PPO with an LSTM."""

from __future__ import annotations

import numpy as np
import pytest
from fast_config import fast_config
from ray.rllib.core import DEFAULT_MODULE_ID

from soc_rllib import PPOLSTMConfig, PPOLSTMMiniGridConfig, SACRecurrent, SACRecurrentConfig
from soc_rllib.algorithms.presets import DEPARTURES, PRESETS
from soc_rllib.experiments import parse_spec
from soc_rllib.experiments.trial_config import build_algorithm_config


def test_recurrent_sac_is_soc_with_one_option_and_no_state_abstraction():
    config = SACRecurrentConfig.from_preset("minigrid-doorkey")
    config.validate()
    assert config.algo_class is SACRecurrent
    assert (config.num_options, config.state_abstraction) == (1, False)
    assert (config.lr, config.alpha) == (PRESETS["minigrid-doorkey"]["lr"], PRESETS["minigrid-doorkey"]["alpha"])
    with pytest.raises(ValueError, match="num_options=1 and state_abstraction=False"):
        SACRecurrentConfig().environment("MiniGrid-Empty-5x5-v0").training(num_options=3).validate()


def test_recurrent_sac_trains_and_its_termination_never_matters(ray_session):
    config = fast_config(SACRecurrentConfig)
    algo = config.build_algo()
    try:
        learner = algo.train()["learners"][DEFAULT_MODULE_ID]
        for key in ("inter_q_loss", "intra_q_loss", "policy_loss"):
            assert np.isfinite(learner[key]), key
        # One option: Q_psi(s', omega) - V(s') is zero, so the termination loss is exactly zero.
        assert learner["termination_loss"] == 0.0
    finally:
        algo.stop()


def test_ppo_lstm_preset_takes_the_domain_env_lr_and_gamma():
    config = PPOLSTMConfig.from_preset("minigrid-empty")
    assert config.env == PRESETS["minigrid-empty"]["env"]
    assert (config.lr, config.gamma) == (PRESETS["minigrid-empty"]["lr"], DEPARTURES["gamma"].value)
    assert PPOLSTMConfig.from_preset("minigrid-empty-thesis").gamma == 0.95
    assert config.model_config["use_lstm"] is True


# rl-starter-files' scripts/train.py defaults, in RLlib's names.
RL_STARTER_FILES_PPO = {
    "lr": 1e-3,
    "gamma": 0.99,
    "lambda_": 0.95,
    "entropy_coeff": 0.01,
    "clip_param": 0.2,
    "num_epochs": 4,
    "minibatch_size": 256,
    "train_batch_size_per_learner": 2048,
    "grad_clip": 0.5,
    "vf_loss_coeff": 0.5,
}


def settings(config, names) -> dict:
    return {name: getattr(config, name) for name in names}


def test_ppo_lstm_minigrid_takes_rl_starter_files_settings_and_only_the_presets_env():
    config = PPOLSTMMiniGridConfig.from_preset("minigrid-doorkey")
    config.validate()
    assert config.env == PRESETS["minigrid-doorkey"]["env"]
    assert settings(config, RL_STARTER_FILES_PPO) == RL_STARTER_FILES_PPO  # not the preset's lr 5e-4
    assert (config.num_env_runners, config.num_envs_per_env_runner, config.get_rollout_fragment_length()) == (1, 8, 256)
    assert config.model_config["use_lstm"] is True
    # RLlib's defaults stay reachable: the plain row is unchanged.
    assert (PPOLSTMConfig().num_epochs, PPOLSTMConfig().lr) == (30, 5e-5)


def test_an_experiment_file_selects_the_tuned_ppo_and_can_override_it():
    spec = parse_spec(
        {
            "name": "tuned",
            "algorithms": ["PPO-MiniGrid", {"name": "PPO-MiniGrid", "label": "slow", "training": {"lr": 3e-4}}],
            "environments": [{"name": "MiniGrid-DoorKey-6x6-v0", "preset": "minigrid-doorkey"}],
            "seeds": [0],
            "budget_env_steps": 4096,
        }
    )
    tuned, slow = (build_algorithm_config(trial, resources={}, eval_episodes=20) for trial in spec.trials)
    assert isinstance(tuned, PPOLSTMMiniGridConfig)
    assert settings(tuned, RL_STARTER_FILES_PPO) == RL_STARTER_FILES_PPO
    assert settings(slow, RL_STARTER_FILES_PPO) == {**RL_STARTER_FILES_PPO, "lr": 3e-4}


@pytest.mark.parametrize("env", ["MiniGrid-DoorKey-6x6-v0", "SparseReacher-v0"])
def test_ppo_lstm_trains_on_the_thesis_envs(ray_session, env):
    config = (
        PPOLSTMConfig()
        .environment(env)
        .env_runners(num_env_runners=1, num_envs_per_env_runner=2)
        .training(train_batch_size_per_learner=200, minibatch_size=100, num_epochs=1)
        .debugging(seed=0)
    )
    algo = config.build_algo()
    try:
        result = algo.train()
        assert np.isfinite(result["learners"][DEFAULT_MODULE_ID]["total_loss"])
        assert result["env_runners"]["num_env_steps_sampled_lifetime"] >= 200
    finally:
        algo.stop()
