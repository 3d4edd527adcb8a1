"""RLlib's built-in SAC with its own defaults: what a user would run on a continuous-control task instead of SOC.

Nothing of SAC is changed: RLlib's MLP module, twin Q, learned temperature and episode replay. The class only
lets an experiment file name it beside the other rows: the library's discount, observations flattened as the
other rows flatten them, the trial's reported series, and ``from_preset`` taking a thesis domain's env and
discount (SAC's learning rates are its own, ``actor_lr``, ``critic_lr`` and ``alpha_lr``).
"""

from __future__ import annotations

from ray.rllib.algorithms.sac import SACConfig
from ray.rllib.algorithms.sac.sac_learner import LOGPS_KEY, QF_LOSS_KEY, QF_MEAN_KEY, TD_ERROR_MEAN_KEY
from ray.rllib.core.learner.learner import POLICY_LOSS_KEY
from ray.rllib.utils.annotations import override

from soc_rllib.algorithms.connectors import FlattenObservationsMixin
from soc_rllib.algorithms.presets import library_default, preset
from soc_rllib.algorithms.reported_series import ReportedSeries
from soc_rllib.algorithms.validation import check_discount_and_clipping

SAC_LEARNER_METRICS = (
    POLICY_LOSS_KEY,
    QF_LOSS_KEY,
    "alpha_loss",
    "alpha_value",
    LOGPS_KEY,
    QF_MEAN_KEY,
    TD_ERROR_MEAN_KEY,
)
"""What RLlib's SAC Learner logs every update."""
SAC_OPTIMIZERS = ("qf", "qf_twin", "policy", "alpha")
"""Its optimizers: one per critic (twin Q is on by default), the policy's and the temperature's."""


class RLlibSACConfig(FlattenObservationsMixin, SACConfig):
    """``SACConfig`` with the library's discount and its trials' reported series."""

    def __init__(self, algo_class: type | None = None) -> None:
        super().__init__(algo_class=algo_class)
        self.gamma = library_default("gamma")

    @classmethod
    def from_preset(cls, name: str) -> RLlibSACConfig:
        """The domain's env and discount."""
        settings = preset(name)
        return cls().environment(settings["env"]).training(gamma=settings["gamma"])

    def reported_series(self) -> ReportedSeries:
        """What its trials report beyond the common keys (``experiments.result_keys``)."""
        optimizers = SAC_OPTIMIZERS if self.twin_q else tuple(name for name in SAC_OPTIMIZERS if name != "qf_twin")
        return ReportedSeries(SAC_LEARNER_METRICS, optimizers=optimizers, replay_buffer=False)

    @override(SACConfig)
    def validate(self) -> None:
        super().validate()
        check_discount_and_clipping(self)
