"""Recurrent SAC through SOC's code path (one option, no termination, no state abstraction)."""

from soc_rllib.algorithms.sac_recurrent.sac_recurrent import SACRecurrent, SACRecurrentConfig

__all__ = ["SACRecurrent", "SACRecurrentConfig"]
