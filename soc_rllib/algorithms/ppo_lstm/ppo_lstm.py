"""RLlib's built-in PPO with an LSTM, set up for the thesis environments: the reference row.

What a user would pick instead of SOC: RLlib's PPO, unchanged, with an LSTM
encoder, a MiniGrid-sized CNN (RLlib's default filters expect large images)
and the uint8 images cast to float at the end of the connector pipelines.
"""

from __future__ import annotations

from ray.rllib.algorithms.ppo import PPOConfig
from ray.rllib.utils.annotations import override

from soc_rllib.algorithms.connectors import FloatObservationsMixin
from soc_rllib.algorithms.presets import preset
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


class PPOLSTMConfig(FloatObservationsMixin, PPOConfig):
    """PPOConfig with an LSTM model and float casting of image observations."""

    def __init__(self, algo_class: type | None = None) -> None:
        super().__init__(algo_class=algo_class)
        self.rl_module(model_config=dict(LSTM_MODEL_CONFIG))
        self.gamma = 0.95

    @classmethod
    def from_preset(cls, name: str) -> PPOLSTMConfig:
        """The domain's env, learning rate and discount (the thesis tables' shared keys)."""
        settings = preset(name)
        return cls().environment(settings["env"]).training(lr=settings["lr"], gamma=settings["gamma"])

    @override(PPOConfig)
    def validate(self) -> None:
        super().validate()
        # RLlib's PPO takes any gamma and grad_clip; the other rows refuse a bad one with these words.
        check_discount_and_clipping(self)
        check_learning_rate(self, "lr")
