"""RLlib's PPO with an LSTM, configured for the thesis environments (the reference row)."""

from soc_rllib.algorithms.ppo_lstm.ppo_lstm import PPOLSTMConfig

__all__ = ["PPOLSTMConfig"]
