"""validation.py: one wording per mistake in every config, refused through RLlib's _value_error (no Ray needed)."""

from __future__ import annotations

import logging

import pytest

from soc_rllib import A2CConfig, OCConfig, PPOLSTMConfig, PPOLSTMMiniGridConfig, SACRecurrentConfig, SOCConfig

MINIGRID = "MiniGrid-Empty-5x5-v0"
CONFIGS = [SOCConfig, OCConfig, SACRecurrentConfig, A2CConfig, PPOLSTMConfig, PPOLSTMMiniGridConfig]


@pytest.fixture
def rllib_warnings(caplog):
    """The warnings of RLlib's config module, which Ray's loggers do not pass on to the root logger."""
    logger = logging.getLogger("ray.rllib.algorithms.algorithm_config")
    logger.addHandler(caplog.handler)
    try:
        yield caplog
    finally:
        logger.removeHandler(caplog.handler)


@pytest.mark.parametrize("config_class", CONFIGS)
@pytest.mark.parametrize(
    "training, message",
    [
        ({"gamma": 2.0}, "gamma must be in (0, 1], got 2.0"),
        ({"grad_clip": -1.0}, "grad_clip must be > 0, or None to switch clipping off, got -1.0"),
        ({"lr": 0.0}, "lr must be > 0, got 0.0"),
    ],
)
def test_every_config_refuses_a_bad_discount_clip_or_lr_in_the_same_words(config_class, training, message):
    config = config_class().environment(MINIGRID).training(**training)
    with pytest.raises(ValueError) as refused:
        config.validate()
    assert str(refused.value).splitlines()[0] == f"{config_class.__name__}: {message}"


@pytest.mark.parametrize(
    "config, message",
    [
        (SOCConfig().training(burn_in_length=True), "burn_in_length must be an integer in [0, sequence_length=20)"),
        (SOCConfig().training(num_options=2.0), "num_options must be an integer >= 1, got 2.0"),
        (SOCConfig().training(replay_buffer_config={"capacity": "1e6"}), "must be an integer >= 1 (env steps)"),
        (SOCConfig().training(store_buffer_in_checkpoints=1), "store_buffer_in_checkpoints must be True or False"),
        (OCConfig().training(init_seed=-1), "init_seed must be an integer >= 0 (or None to draw the weights from"),
        (A2CConfig().training(core="rim", top_k=True), "top_k must be an integer in [1, num_mechanisms=4], got True"),
    ],
)
def test_integers_and_flags_are_checked_in_one_place(config, message):
    with pytest.raises(ValueError) as refused:
        config.environment(MINIGRID).validate()
    assert message in str(refused.value)


@pytest.mark.parametrize("config_class", CONFIGS)
def test_with_validation_off_a_bad_value_is_only_logged(config_class, rllib_warnings):
    config = config_class().environment(MINIGRID).training(gamma=2.0).experimental(_validate_config=False)
    config.validate()
    assert f"{config_class.__name__}: gamma must be in (0, 1], got 2.0" in rllib_warnings.text


def test_an_unknown_env_is_refused_through_the_same_channel(rllib_warnings):
    with pytest.raises(ValueError, match="SOCConfig: unknown environment 'NoSuchEnv-v0'"):
        SOCConfig().environment("NoSuchEnv-v0").validate()
    SOCConfig().environment("NoSuchEnv-v0").experimental(_validate_config=False).validate()
    assert "unknown environment 'NoSuchEnv-v0'" in rllib_warnings.text
