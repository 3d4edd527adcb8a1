"""State-Abstracted Option-Critic (SOC)."""

from soc_rllib.algorithms.soc.soc import SOC, SOCConfig

__all__ = ["SOC", "SOCConfig"]
