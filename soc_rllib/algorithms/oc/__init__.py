"""Option-critic (OC), the temporal-abstraction-only baseline."""

from soc_rllib.algorithms.oc.oc import OC, OCConfig

__all__ = ["OC", "OCConfig"]
