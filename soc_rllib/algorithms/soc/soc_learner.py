"""SOC's Learner: wires the batch and the module's outputs to the losses of ``losses.py``.

One backward pass over the sum of the four losses trains every component: each
loss detaches what belongs to another component (targets, the advantage, the
critics in the policy loss, beta's input), so each optimiser (critic, actor,
termination) only ever sees its own component's gradient.
"""

from __future__ import annotations

from typing import Any

import torch
from ray.rllib.core.columns import Columns
from ray.rllib.core.learner.torch.torch_learner import TorchLearner
from ray.rllib.core.rl_module.apis import TargetNetworkAPI
from ray.rllib.utils.annotations import override

from soc_rllib.algorithms.soc import losses
from soc_rllib.algorithms.soc.sequence_replay import LOSS_MASK, OPTIONS
from soc_rllib.algorithms.soc.soc_rl_module import BETA_NEXT, CRITIC_HIDDEN, POLICY_OUT, TARGET_CRITIC_HIDDEN
from soc_rllib.algorithms.threads import use_learner_threads

INTER_Q_LOSS = "inter_q_loss"
INTRA_Q_LOSS = "intra_q_loss"
POLICY_LOSS = "policy_loss"
TERMINATION_LOSS = "termination_loss"
COMPONENTS = ("critic", "actor", "termination")


def gather_last(values: torch.Tensor, index: torch.Tensor) -> torch.Tensor:
    """``values[..., index]``: pick along the last axis, ``index`` broadcast to ``values.shape[:-1]``."""
    index = index.long().expand(values.shape[:-1])
    return values.gather(-1, index.unsqueeze(-1)).squeeze(-1)


class SOCTorchLearner(TorchLearner):
    """Trains SOC's critics, intra-option policy and termination (thesis Algorithm 1)."""

    @override(TorchLearner)
    def build(self) -> None:
        use_learner_threads(self.config)
        super().build()
        self.module.foreach_module(
            lambda _, module: module.make_target_networks() if isinstance(module, TargetNetworkAPI) else None
        )

    @override(TorchLearner)
    def configure_optimizers_for_module(self, module_id: str, config=None) -> None:
        module = self._module[module_id]
        for component, network in zip(COMPONENTS, (module.critics, module.policy, module.termination)):
            params = self.get_parameters(network)
            self.register_optimizer(
                module_id=module_id,
                optimizer_name=component,
                optimizer=torch.optim.Adam(params, eps=1e-7, foreach=True),
                params=params,
                lr_or_lr_schedule=config.component_lr(component),
            )

    @override(TorchLearner)
    def compute_loss_for_module(
        self, *, module_id: str, config, batch: dict[str, Any], fwd_out: dict[str, torch.Tensor]
    ) -> torch.Tensor:
        module = self._module[module_id].unwrapped()
        critics = module.critics
        mask = batch[LOSS_MASK]
        options, actions = batch[OPTIONS], batch[Columns.ACTIONS]
        rewards, terminated = batch[Columns.REWARDS], batch[Columns.TERMINATEDS]
        hidden, target_hidden = fwd_out[CRITIC_HIDDEN], fwd_out[TARGET_CRITIC_HIDDEN]  # [4, N, T+1, H]
        alpha = config.alpha

        # Inter-option values at s_t and s_{t+1}: online and target twins [2, N, T+1, O].
        q_psi = critics.inter_q(hidden)
        q_psi_target = critics.inter_q(target_hidden)
        q_psi_taken = gather_last(q_psi[:, :, :-1], options)  # [2, N, T]
        q_psi_next_online = q_psi[:, :, 1:].min(dim=0).values.detach()  # [N, T, O]
        q_psi_next_target = q_psi_target[:, :, 1:].min(dim=0).values

        # beta(s_{t+1}, omega_t): the option in use at t, judged in the next state.
        beta_next = gather_last(fwd_out[BETA_NEXT], options)

        # Intra-option critics and the policy of the option in use.
        if module.discrete:
            q_phi = gather_last(critics.intra_q_discrete(hidden[:, :, :-1]).transpose(-1, -2), options.unsqueeze(-1))
            q_phi_target = gather_last(
                critics.intra_q_discrete(target_hidden[:, :, :-1]).transpose(-1, -2), options.unsqueeze(-1)
            )  # [2, N, T, A]
            log_pi = torch.log_softmax(fwd_out[POLICY_OUT], dim=-1)
            pi = log_pi.exp()
            q_phi_taken = gather_last(q_phi, actions)
            inter_target = losses.inter_q_target_discrete(pi, log_pi, q_phi_target.min(dim=0).values, alpha)
            policy_loss = losses.intra_option_policy_loss_discrete(pi, log_pi, q_phi.min(dim=0).values, alpha, mask)
            entropy = -(pi * log_pi).sum(-1)
        else:
            sampled, log_pi_sampled = module.squashed_gaussian_sample(fwd_out[POLICY_OUT])
            q_phi_taken = gather_last(critics.intra_q_continuous(hidden[:, :, :-1], actions), options)
            q_target_sampled = gather_last(critics.intra_q_continuous(target_hidden[:, :, :-1], sampled), options)
            q_frozen_sampled = gather_last(critics.intra_q_continuous(hidden[:, :, :-1], sampled, frozen=True), options)
            inter_target = losses.inter_q_target_continuous(log_pi_sampled, q_target_sampled.min(dim=0).values, alpha)
            policy_loss = losses.intra_option_policy_loss_continuous(
                log_pi_sampled, q_frozen_sampled.min(dim=0).values, alpha, mask
            )
            entropy = -log_pi_sampled

        inter_q_loss = losses.inter_q_loss(tuple(q_psi_taken), inter_target, mask)
        intra_target = losses.intra_q_target(
            rewards,
            terminated,
            config.gamma,
            beta_next.detach(),
            gather_last(q_psi_next_target, options),
            losses.option_values(q_psi_next_target),
        )
        intra_q_loss = losses.intra_q_loss(tuple(q_phi_taken), intra_target, mask)
        termination_loss = losses.termination_loss(
            beta_next,
            gather_last(q_psi_next_online, options),
            losses.option_values(q_psi_next_online),
            terminated,
            config.termination_margin,
            mask,
        )

        self.metrics.log_dict(
            {
                INTER_Q_LOSS: inter_q_loss,
                INTRA_Q_LOSS: intra_q_loss,
                POLICY_LOSS: policy_loss,
                TERMINATION_LOSS: termination_loss,
                "mean_inter_q": losses.masked_mean(q_psi_taken[0].detach(), mask),
                "mean_intra_q": losses.masked_mean(q_phi_taken[0].detach(), mask),
                "policy_entropy": losses.masked_mean(entropy.detach(), mask),
                "mean_beta": losses.masked_mean(beta_next.detach(), mask),
                "alpha": float(alpha),
            },
            key=module_id,
            window=1,
        )
        return inter_q_loss + intra_q_loss + policy_loss + termination_loss

    @override(TorchLearner)
    def after_gradient_based_update(self, *, timesteps: dict[str, Any]) -> None:
        super().after_gradient_based_update(timesteps=timesteps)
        for module_id, module in self.module._rl_modules.items():
            module = module.unwrapped()
            for online, target in module.get_target_network_pairs():
                losses.polyak_update(target.parameters(), online.parameters(), self.config.tau)
            selection = module.mechanism_selection()
            if selection is not None:
                _, active = selection
                for option, row in enumerate(active.tolist()):
                    for mechanism, is_active in enumerate(row):
                        self.metrics.log_value(
                            (module_id, f"active_mechanisms/option_{option}/mechanism_{mechanism}"),
                            float(is_active),
                            window=1,
                        )
