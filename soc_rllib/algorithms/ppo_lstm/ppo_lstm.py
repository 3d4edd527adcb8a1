"""RLlib's built-in PPO with an LSTM, set up for the thesis environments: the reference rows.

What a user would pick instead of SOC: RLlib's PPO, unchanged, with an LSTM
encoder, a MiniGrid-sized CNN (RLlib's default filters expect large images)
and the uint8 images cast to float at the end of the connector pipelines.
``PPOLSTMConfig`` keeps RLlib's PPO defaults; ``PPOLSTMMiniGridConfig`` takes
the settings of a public MiniGrid PPO setup, as a user who tunes PPO for
MiniGrid would.
"""

from __future__ import annotations

from ray.rllib.algorithms.ppo import PPOConfig
from ray.rllib.algorithms.ppo.ppo import (
    LEARNER_RESULTS_CURR_ENTROPY_COEFF_KEY,
    LEARNER_RESULTS_CURR_KL_COEFF_KEY,
    LEARNER_RESULTS_KL_KEY,
    LEARNER_RESULTS_VF_EXPLAINED_VAR_KEY,
    LEARNER_RESULTS_VF_LOSS_UNCLIPPED_KEY,
)
from ray.rllib.core.learner.learner import ENTROPY_KEY, POLICY_LOSS_KEY, VF_LOSS_KEY
from ray.rllib.utils.annotations import override

from soc_rllib.algorithms.connectors import FlattenObservationsMixin, FloatObservationsMixin
from soc_rllib.algorithms.presets import library_default, preset
from soc_rllib.algorithms.reported_series import ReportedSeries
from soc_rllib.algorithms.validation import check_discount_and_clipping, check_learning_rate

# 7x7 MiniGrid view -> 1x1 after three 2x2 convolutions (stride 1).
MINIGRID_CONV_FILTERS = [[16, [2, 2], 1], [32, [2, 2], 1], [64, [2, 2], 1]]
LSTM_MODEL_CONFIG = {
    "use_lstm": True,
    "lstm_cell_size": 32,
    "max_seq_len": 20,
    "conv_filters": MINIGRID_CONV_FILTERS,
    "fcnet_hiddens": [64],
}


PPO_LEARNER_METRICS = (
    POLICY_LOSS_KEY,
    VF_LOSS_KEY,
    LEARNER_RESULTS_VF_LOSS_UNCLIPPED_KEY,
    LEARNER_RESULTS_VF_EXPLAINED_VAR_KEY,
    ENTROPY_KEY,
    LEARNER_RESULTS_KL_KEY,
    LEARNER_RESULTS_CURR_ENTROPY_COEFF_KEY,
)
"""What RLlib's PPO Learner logs every update (its KL coefficient too when the KL loss is on)."""


class PPOLSTMConfig(FlattenObservationsMixin, FloatObservationsMixin, PPOConfig):
    """PPOConfig with an LSTM model and float casting of image observations."""

    def __init__(self, algo_class: type | None = None) -> None:
        super().__init__(algo_class=algo_class)
        self.rl_module(model_config=dict(LSTM_MODEL_CONFIG))
        self.gamma = library_default("gamma")

    @classmethod
    def from_preset(cls, name: str) -> PPOLSTMConfig:
        """The domain's env, learning rate and discount (the thesis tables' shared keys)."""
        settings = preset(name)
        return cls().environment(settings["env"]).training(lr=settings["lr"], gamma=settings["gamma"])

    def reported_series(self) -> ReportedSeries:
        """What its trials report beyond the common keys (``experiments.result_keys``)."""
        kl_coefficient = (LEARNER_RESULTS_CURR_KL_COEFF_KEY,) if self.use_kl_loss else ()
        return ReportedSeries((*PPO_LEARNER_METRICS, *kl_coefficient))

    @override(PPOConfig)
    def validate(self) -> None:
        super().validate()
        # RLlib's PPO takes any gamma and grad_clip; the other rows refuse a bad one with these words.
        check_discount_and_clipping(self)
        check_learning_rate(self, "lr")


MINIGRID_PPO_ENV_RUNNERS = {"num_env_runners": 1, "num_envs_per_env_runner": 8, "rollout_fragment_length": 256}
"""8 envs x 256 steps = the 2,048 steps of an update, rl-starter-files' 16 processes x 128 frames."""
MINIGRID_PPO_TRAINING = {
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
"""The PPO defaults of rl-starter-files' ``scripts/train.py``, in RLlib's names (see ``PPOLSTMMiniGridConfig``)."""


class PPOLSTMMiniGridConfig(PPOLSTMConfig):
    """PPOLSTMConfig with the PPO defaults of lcswillems' rl-starter-files, a well-known public MiniGrid setup.

    Source: https://github.com/lcswillems/rl-starter-files, ``scripts/train.py``
    (PPO of its torch-ac library): lr 1e-3, discount 0.99, GAE lambda 0.95,
    entropy coefficient 0.01, clip 0.2, 4 epochs, minibatches of 256, 2,048 steps
    per update (16 processes x 128 frames there; here one EnvRunner with 8 envs
    and fragments of 256), gradient norm clip 0.5, value loss coefficient 0.5.
    RLlib's PPO default of 30 epochs over 4,000 steps trains at 78 env steps/s on
    the project's machine; these settings reached evaluation return 0.90 on
    MiniGrid-DoorKey-6x6-v0 in 74k env steps (197 s) there.

    Where the two PPOs differ, RLlib's own settings stay: its adaptive KL penalty
    (torch-ac has none) and its clip of the value loss at ``vf_clip_param``
    (torch-ac clips the change of the value by 0.2). The model is this module's
    LSTM (rl-starter-files adds memory only with ``--recurrence`` > 1).
    ``from_preset`` takes only the domain's environment.
    """

    def __init__(self, algo_class: type | None = None) -> None:
        super().__init__(algo_class=algo_class)
        self.training(**MINIGRID_PPO_TRAINING)
        self.env_runners(**MINIGRID_PPO_ENV_RUNNERS)

    @classmethod
    def from_preset(cls, name: str) -> PPOLSTMMiniGridConfig:
        """The domain's env only: the preset's lr and gamma are the thesis's, these settings are the source's."""
        return cls().environment(preset(name)["env"])
