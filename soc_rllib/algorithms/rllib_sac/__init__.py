"""RLlib's own SAC, unchanged: the reference row for continuous control (Pendulum)."""

from soc_rllib.algorithms.rllib_sac.rllib_sac import RLlibSACConfig

__all__ = ["RLlibSACConfig"]
