"""RLlib's PPO with an LSTM, configured for the thesis environments (the reference rows)."""

from soc_rllib.algorithms.ppo_lstm.ppo_lstm import PPOLSTMConfig, PPOLSTMMiniGridConfig

__all__ = ["PPOLSTMConfig", "PPOLSTMMiniGridConfig"]
