"""Option-critic (OC) with entropy maximisation: SOC without state abstraction.

The thesis's OC baseline (5.2) shares everything with SOC but the intra-option
policy, which is one LSTM over the full state, and the termination, which reads
the full state instead of an option's factored state.
"""

from __future__ import annotations

from ray.rllib.utils.annotations import override

from soc_rllib.algorithms.soc.soc import SOC, SOCConfig


class OCConfig(SOCConfig):
    """SOCConfig with ``state_abstraction=False``."""

    def __init__(self, algo_class: type | None = None) -> None:
        super().__init__(algo_class=algo_class or OC)
        self.state_abstraction = False


class OC(SOC):
    @classmethod
    @override(SOC)
    def get_default_config(cls) -> OCConfig:
        return OCConfig()
