"""State-Abstracted Option-Critic (SOC) and its baselines for Ray RLlib.

Importing the package registers every environment name with gymnasium and
with Ray's cluster-wide registry, so RLlib EnvRunners and Tune trials resolve
them on any worker.
"""

from soc_rllib import envs  # noqa: F401  (registers the environment names)
from soc_rllib.algorithms.a2c import A2C, A2CConfig
from soc_rllib.algorithms.oc import OC, OCConfig
from soc_rllib.algorithms.ppo_lstm import PPOLSTMConfig, PPOLSTMMiniGridConfig
from soc_rllib.algorithms.rllib_sac import RLlibSACConfig
from soc_rllib.algorithms.sac_recurrent import SACRecurrent, SACRecurrentConfig
from soc_rllib.algorithms.soc import SOC, SOCConfig

__version__ = "0.1.0"
__all__ = [
    "A2C",
    "OC",
    "SOC",
    "A2CConfig",
    "OCConfig",
    "PPOLSTMConfig",
    "PPOLSTMMiniGridConfig",
    "RLlibSACConfig",
    "SACRecurrent",
    "SACRecurrentConfig",
    "SOCConfig",
]
