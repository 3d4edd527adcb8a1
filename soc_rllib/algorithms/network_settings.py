"""Network and optimiser settings of SOC and A2C: one default each, so that the baselines differ from SOC in the core.

Each is a keyword of ``SOCConfig.training`` (so also OC's and SAC's) and, but for
``termination_hidden_size``, of ``A2CConfig.training``. The sizes reach the
modules through ``model_config``; ``adam_epsilon`` reaches the Learners.
"""

from __future__ import annotations

from types import MappingProxyType
from typing import Any

NETWORK_DEFAULTS = MappingProxyType(
    {
        # Width of the two-layer MLP that encodes vector observations (MiniGrid's CNN has fixed channels).
        "encoder_hidden_size": 64,
        # LSTM size of beta (SOC's termination network; A2C has none).
        "termination_hidden_size": 32,
        # Eq. 3.22 is one softmax attention; with 6-unit mechanisms a small key suffices.
        "comm_num_heads": 1,
        "comm_key_size": 16,
        "adam_epsilon": 1e-7,
    }
)

SHARED_MODEL_CONFIG_KEYS = ("encoder_hidden_size", "comm_num_heads", "comm_key_size")
"""The sizes that both SOC's and A2C's modules read from ``model_config``."""


def shared_model_config(config) -> dict[str, Any]:
    """The config's values of ``SHARED_MODEL_CONFIG_KEYS``, for ``_model_config_auto_includes``."""
    return {key: getattr(config, key) for key in SHARED_MODEL_CONFIG_KEYS}


def model_setting(model_config: dict[str, Any], key: str) -> Any:
    """``key`` of a module's ``model_config``; a checkpoint written before the setting existed gets its default."""
    return model_config.get(key, NETWORK_DEFAULTS[key])
