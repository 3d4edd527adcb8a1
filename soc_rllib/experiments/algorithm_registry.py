"""The algorithm names of experiment files, and the training settings each one takes."""

from __future__ import annotations

import inspect
from collections.abc import Mapping
from typing import Any

from soc_rllib.algorithms.a2c.a2c import A2CConfig
from soc_rllib.algorithms.oc.oc import OCConfig
from soc_rllib.algorithms.ppo_lstm.ppo_lstm import PPOLSTMConfig, PPOLSTMMiniGridConfig
from soc_rllib.algorithms.rllib_sac.rllib_sac import RLlibSACConfig
from soc_rllib.algorithms.sac_recurrent.sac_recurrent import SACRecurrentConfig
from soc_rllib.algorithms.soc.soc import SOCConfig

ALGORITHMS: Mapping[str, tuple[type, dict[str, Any]]] = {
    "SOC": (SOCConfig, {}),
    "OC": (OCConfig, {}),
    "A2C": (A2CConfig, {"core": "lstm"}),
    "A2C-RIM": (A2CConfig, {"core": "rim"}),
    "SAC": (SACRecurrentConfig, {}),
    "PPO": (PPOLSTMConfig, {}),
    "PPO-MiniGrid": (PPOLSTMMiniGridConfig, {}),
    "RLlib-SAC": (RLlibSACConfig, {}),
}
"""Each name's config class and the settings that make the row (A2C and A2C-RIM differ in their core)."""


def training_keys(algorithm_name: str) -> set[str]:
    """The keyword arguments of the algorithm config's ``training()`` (its own and RLlib's), less the fixed ones."""
    config_class, fixed = ALGORITHMS[algorithm_name]
    keys = set()
    for klass in config_class.__mro__:
        method = klass.__dict__.get("training")
        if method is not None:
            keys |= {
                name
                for name, parameter in inspect.signature(method).parameters.items()
                if parameter.kind is inspect.Parameter.KEYWORD_ONLY
            }
    return keys - set(fixed)


def training_key_refusal(key: str, algorithm_names) -> str | None:
    """Why ``key`` is no training setting of some algorithm of ``algorithm_names``, or None when all take it."""
    for name in algorithm_names:
        allowed = training_keys(name)
        if key not in allowed:
            return f"{name} has no training setting {key!r}; allowed: {', '.join(sorted(allowed))}"
    return None
