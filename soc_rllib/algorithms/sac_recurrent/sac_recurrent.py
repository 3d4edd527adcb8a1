"""Recurrent soft actor-critic (discrete or continuous): the CRADOL paper's SAC row.

It is SOC's code path with one option and no state abstraction. With a single
option the inter-option critic is the soft state value V(s) (eq. 3.19 becomes
SAC's value target), V(s') = Q_psi(s', omega) makes the intra-option target
r + gamma V(s') whatever beta says, and the termination advantage
Q_psi(s', omega) - V(s') is zero, so beta never matters: SOC's losses reduce
exactly to SAC's with an LSTM actor and twin LSTM critics.
"""

from __future__ import annotations

from ray.rllib.utils.annotations import override

from soc_rllib.algorithms.soc.soc import SOC, SOCConfig
from soc_rllib.algorithms.validation import fail


class SACRecurrentConfig(SOCConfig):
    """SOCConfig fixed to one option without state abstraction."""

    def __init__(self, algo_class: type | None = None) -> None:
        super().__init__(algo_class=algo_class or SACRecurrent)
        self.num_options = 1
        self.state_abstraction = False
        # With one option there is nothing to switch to: a margin would only push beta to 0, to no effect.
        self.termination_margin = 0.0

    @classmethod
    def from_preset(cls, name: str) -> SACRecurrentConfig:
        """The domain's shared settings (env, lr, alpha, gamma, sizes), still with one option."""
        return super().from_preset(name).training(num_options=1, state_abstraction=False, termination_margin=0.0)

    @override(SOCConfig)
    def validate(self) -> None:
        super().validate()
        if self.num_options != 1 or self.state_abstraction:
            fail(self, "recurrent SAC is SOC with num_options=1 and state_abstraction=False; use SOCConfig otherwise")


class SACRecurrent(SOC):
    @classmethod
    @override(SOC)
    def get_default_config(cls) -> SACRecurrentConfig:
        return SACRecurrentConfig()
