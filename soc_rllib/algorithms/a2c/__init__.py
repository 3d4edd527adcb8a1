"""A2C and A2C-RIM, the thesis's non-option baselines."""

from soc_rllib.algorithms.a2c.a2c import A2C, A2CConfig

__all__ = ["A2C", "A2CConfig"]
