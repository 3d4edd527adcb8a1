"""A2C's Learner: wires the rollout batch and the module's outputs to ``losses.py``.

One forward pass gives the policy and the values of every step plus the
bootstrap value after each row's last step; the advantages are computed from
those (detached) values, so no second value pass is needed. RLlib's default
optimiser, Adam, takes SOC's epsilon (``adam_epsilon``); its gradient clipping
(``grad_clip``, ``grad_clip_by``) applies unchanged.
"""

from __future__ import annotations

from typing import Any

import torch
from ray.rllib.core.columns import Columns
from ray.rllib.core.learner.learner import ENTROPY_KEY, POLICY_LOSS_KEY, VF_LOSS_KEY
from ray.rllib.core.learner.torch.torch_learner import TorchLearner
from ray.rllib.utils.annotations import override

from soc_rllib.algorithms.a2c import losses
from soc_rllib.algorithms.tensor_ops import masked_mean
from soc_rllib.algorithms.threads import set_threads_in_learner_actor

MEAN_ADVANTAGE_KEY = "mean_advantage"
MEAN_VALUE_KEY = "mean_value"


class A2CTorchLearner(TorchLearner):
    """Trains actor and critic together on the latest on-policy rollout."""

    @override(TorchLearner)
    def build(self) -> None:
        set_threads_in_learner_actor(self.config)
        super().build()

    @override(TorchLearner)
    def configure_optimizers_for_module(self, module_id: str, config=None) -> None:
        # RLlib's default optimiser with the configured epsilon instead of PyTorch's 1e-8.
        params = self.get_parameters(self._module[module_id])
        self.register_optimizer(
            module_id=module_id,
            optimizer=torch.optim.Adam(params, eps=config.adam_epsilon),
            params=params,
            lr_or_lr_schedule=config.lr,
        )

    @override(TorchLearner)
    def compute_loss_for_module(
        self, *, module_id: str, config, batch: dict[str, Any], fwd_out: dict[str, torch.Tensor]
    ) -> torch.Tensor:
        module = self._module[module_id].unwrapped()
        mask = batch[Columns.LOSS_MASK]
        values = fwd_out[Columns.VF_PREDS]  # [N, T + 1]
        dist = module.get_train_action_dist_cls().from_logits(fwd_out[Columns.ACTION_DIST_INPUTS][:, :-1])
        advantages, value_targets = losses.advantages(
            batch[Columns.REWARDS], values.detach(), batch[Columns.TERMINATEDS], mask, config.gamma, config.lambda_
        )
        terms = losses.a2c_loss(
            dist.logp(batch[Columns.ACTIONS]),
            dist.entropy(),
            values[:, :-1],
            advantages,
            value_targets,
            mask,
            config.vf_loss_coeff,
            config.entropy_coeff,
        )
        self.metrics.log_dict(
            {
                POLICY_LOSS_KEY: terms.policy,
                VF_LOSS_KEY: terms.value,
                ENTROPY_KEY: terms.entropy,
                MEAN_ADVANTAGE_KEY: masked_mean(advantages, mask),
                MEAN_VALUE_KEY: masked_mean(values[:, :-1].detach(), mask),
            },
            key=module_id,
            window=1,
        )
        return terms.total
