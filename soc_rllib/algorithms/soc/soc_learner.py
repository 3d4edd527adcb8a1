"""SOC's Learner: wires the batch and the module's outputs to the losses of ``losses.py``.

One backward pass over the sum of the four losses trains every component: each
loss detaches what belongs to another component (targets, the advantage, the
critics in the policy loss, beta's input), so each optimiser (critic, actor,
termination) only ever sees its own component's gradient.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import torch
from ray.rllib.core.columns import Columns
from ray.rllib.core.learner.torch.torch_learner import TorchLearner
from ray.rllib.core.rl_module.apis import TargetNetworkAPI
from ray.rllib.core.rl_module.multi_rl_module import MultiRLModuleSpec
from ray.rllib.utils.annotations import override

from soc_rllib.algorithms.soc import losses
from soc_rllib.algorithms.soc.columns import (
    ALPHA,
    ALPHA_LOSS,
    BETA_NEXT,
    CRITIC_HIDDEN,
    DISCRIMINATOR_LOSS,
    INTER_Q_LOSS,
    INTEREST_LOSS,
    INTRA_Q_LOSS,
    LOSS_MASK,
    LOSS_NAMES,
    MARGIN_LOSS,
    MEAN_BETA,
    MEAN_INTER_Q,
    MEAN_INTEREST,
    MEAN_INTRA_Q,
    OPTION_STATE_INFORMATION,
    OPTIONS,
    POLICY_ENTROPY,
    POLICY_LOSS,
    POLICY_OUT,
    POLICY_OUT_EVERY_OPTION,
    SEQUENCE_LENGTHS,
    TARGET_CRITIC_HIDDEN,
    TERMINATION_LOSS,
    TERMINATION_MARGIN,
    active_mechanism_metric,
)
from soc_rllib.algorithms.soc.policy_over_options import policy_over_options_probs
from soc_rllib.algorithms.target_networks import polyak_update
from soc_rllib.algorithms.tensor_ops import masked_mean
from soc_rllib.algorithms.threads import set_threads_in_learner_actor
from soc_rllib.algorithms.validation import check_learner_device

COMPONENTS = ("critic", "actor", "termination")
ALPHA_COMPONENT = "alpha"
MARGIN_COMPONENT = "margin"
DISCRIMINATOR_COMPONENT = "discriminator"
SELECTION_COMPONENT = "selection"
INTEREST_COMPONENT = "interest"
"""Optimizer names: one per component; ``alpha``, ``margin``, ``discriminator`` and ``interest`` only when they
are learned, ``selection`` (W^P alone, out of the actor's) only when ``selection_lr`` is a rate above 0."""
KEPT_ON_RESET = {ALPHA_COMPONENT: "temperature.", MARGIN_COMPONENT: "margins."}
"""What a network reset leaves alone, by optimizer name: the dual variables (a learned alpha and margin), whose
module state lives under these prefixes; they track targets, not features, so a fresh start would only undo them."""
FROZEN_SELECTION_KEY = "policy.core.option_table"
"""W^P's key in the module's state dict: kept on a reset where ``selection_lr`` is 0."""
LOGGED_METRICS = (
    INTER_Q_LOSS,
    INTRA_Q_LOSS,
    POLICY_LOSS,
    TERMINATION_LOSS,
    MEAN_INTER_Q,
    MEAN_INTRA_Q,
    POLICY_ENTROPY,
    MEAN_BETA,
    ALPHA,
    TERMINATION_MARGIN,
)
"""What every update logs; the learned alpha's and margin's losses and the active mechanisms by setting."""


def gather_last(values: torch.Tensor, index: torch.Tensor) -> torch.Tensor:
    """``values[..., index]``: pick along the last axis, ``index`` broadcast to ``values.shape[:-1]``."""
    index = index.long().expand(values.shape[:-1])
    return values.gather(-1, index.unsqueeze(-1)).squeeze(-1)


def configured_state_value(q_psi: torch.Tensor, config, interest: torch.Tensor | None = None) -> torch.Tensor:
    """V_psi(s) of ``q_psi [*, O]``: the max (eq. 3.13) or the expectation under pi_Omega (eq. 3.15).

    ``config.option_value == "policy"`` takes the expectation under the policy over
    options that acts (epsilon-greedy or Boltzmann on the same values, reweighted by
    ``interest [*, O]`` where interest functions are learned); there the greedy option's
    advantage is positive, so its beta is pushed down.
    """
    if config.option_value == "max":
        return losses.state_values(q_psi)
    probs = policy_over_options_probs(
        q_psi,
        config.option_selection,
        config.option_epsilon,
        config.option_temperature,
        None if interest is None else interest.detach(),
    )
    return losses.state_values(q_psi, probs)


class PolicyTerms(NamedTuple):
    """What the intra-option critics and the policy of the option in use give the losses.

    Under ``other_options_weight > 0`` each tensor has a trailing option axis: every option's.
    """

    q_phi_taken: torch.Tensor  # [2, N, T]: each twin's Q_phi(s_t, omega_t, a_t)
    inter_target: torch.Tensor  # [N, T]: the soft target of Q_psi(s_t, omega_t)
    policy_loss: torch.Tensor  # scalar
    entropy: torch.Tensor  # [N, T]: of pi(. | s_t, omega_t), a one-sample estimate for continuous actions


def discrete_policy_terms(
    module, batch: dict[str, Any], fwd_out: dict[str, torch.Tensor], alpha: torch.Tensor
) -> PolicyTerms:
    """Discrete actions: expectations over every action (eqs. 3.19, 3.20)."""
    options = batch[OPTIONS].unsqueeze(-1)
    hidden, target_hidden = fwd_out[CRITIC_HIDDEN][:, :, :-1], fwd_out[TARGET_CRITIC_HIDDEN][:, :, :-1]
    q_phi = gather_last(module.critics.intra_q_discrete(hidden).transpose(-1, -2), options)  # [2, N, T, A]
    with torch.no_grad():
        q_phi_target = gather_last(module.target_critics.intra_q_discrete(target_hidden).transpose(-1, -2), options)
    log_pi = torch.log_softmax(fwd_out[POLICY_OUT], dim=-1)
    pi = log_pi.exp()
    alpha = alpha.unsqueeze(-1)
    return PolicyTerms(
        q_phi_taken=gather_last(q_phi, batch[Columns.ACTIONS]),
        inter_target=losses.inter_q_target_discrete(pi, log_pi, q_phi_target.min(dim=0).values, alpha),
        policy_loss=losses.intra_option_policy_loss_discrete(
            pi, log_pi, q_phi.min(dim=0).values, alpha, batch[LOSS_MASK]
        ),
        entropy=-(pi * log_pi).sum(-1),
    )


def continuous_policy_terms(
    module, batch: dict[str, Any], fwd_out: dict[str, torch.Tensor], alpha: torch.Tensor
) -> PolicyTerms:
    """Continuous actions: one reparameterised tanh-Gaussian sample per step (eqs. 3.14, 3.16, 3.17)."""
    options = batch[OPTIONS]
    critics = module.critics
    hidden, target_hidden = fwd_out[CRITIC_HIDDEN][:, :, :-1], fwd_out[TARGET_CRITIC_HIDDEN][:, :, :-1]
    sampled, log_pi_sampled = module.squashed_gaussian_sample(fwd_out[POLICY_OUT])
    with torch.no_grad():
        q_target_sampled = gather_last(module.target_critics.intra_q_continuous(target_hidden, sampled), options)
    q_frozen_sampled = gather_last(critics.intra_q_continuous(hidden, sampled, frozen=True), options)
    return PolicyTerms(
        q_phi_taken=gather_last(critics.intra_q_continuous(hidden, batch[Columns.ACTIONS]), options),
        inter_target=losses.inter_q_target_continuous(log_pi_sampled, q_target_sampled.min(dim=0).values, alpha),
        policy_loss=losses.intra_option_policy_loss_continuous(
            log_pi_sampled, q_frozen_sampled.min(dim=0).values, alpha, batch[LOSS_MASK]
        ),
        entropy=-log_pi_sampled,
    )


def intra_option_target(
    config,
    batch: dict[str, Any],
    beta_next: torch.Tensor,
    q_psi_next_target: torch.Tensor,
    alpha: torch.Tensor,
    entropy: torch.Tensor,
    rewards: torch.Tensor,
    interest_next: torch.Tensor | None = None,
) -> torch.Tensor:
    """The intra-option critics' target: one step (eq. 3.15), or Peng's Q(lambda) with ``td_lambda > 0``.

    ``rewards`` are the environment's, plus the diversity bonus where ``option_diversity`` pays one.
    Q(lambda) adds the soft value's entropy term ``alpha * entropy`` where it continues along the sequence.
    """
    options, terminated = batch[OPTIONS], batch[Columns.TERMINATEDS]
    beta = beta_next.detach()
    q_next_current_option = gather_last(q_psi_next_target, options)
    v_next = configured_state_value(q_psi_next_target, config, interest_next)
    if config.td_lambda == 0.0:
        return losses.intra_q_target(rewards, terminated, config.gamma, beta, q_next_current_option, v_next)
    u_next = (1.0 - beta) * q_next_current_option + beta * v_next
    soft_bonus = (alpha * entropy).detach()
    soft_bonus_next = torch.cat([soft_bonus[:, 1:], torch.zeros_like(soft_bonus[:, :1])], dim=1)
    steps = torch.arange(rewards.shape[1], device=rewards.device)
    valid = steps < batch[SEQUENCE_LENGTHS].unsqueeze(-1)
    return losses.lambda_returns(rewards, terminated, config.gamma, u_next, soft_bonus_next, valid, config.td_lambda)


def in_use_option_weights(options: torch.Tensor, num_options: int, other_weight: float) -> torch.Tensor:
    """``[N, T, O]``: 1 for the option in use at each step, ``other_weight`` for every other option."""
    in_use = torch.nn.functional.one_hot(options.long(), num_options).to(torch.get_default_dtype())
    return other_weight + (1.0 - other_weight) * in_use


def discrete_policy_terms_every_option(
    module, batch: dict[str, Any], fwd_out: dict[str, torch.Tensor], alpha_per_option: torch.Tensor, weights
) -> PolicyTerms:
    """:func:`discrete_policy_terms` for every option at every step: each tensor gains an option axis."""
    hidden, target_hidden = fwd_out[CRITIC_HIDDEN][:, :, :-1], fwd_out[TARGET_CRITIC_HIDDEN][:, :, :-1]
    q_phi = module.critics.intra_q_discrete(hidden)  # [2, N, T, O, A]
    with torch.no_grad():
        q_phi_target = module.target_critics.intra_q_discrete(target_hidden)
    log_pi = torch.log_softmax(fwd_out[POLICY_OUT_EVERY_OPTION], dim=-1)  # [N, T, O, A]
    pi = log_pi.exp()
    alpha = alpha_per_option.unsqueeze(-1)  # [O, 1]
    actions = batch[Columns.ACTIONS].long().unsqueeze(-1).expand(weights.shape)  # [N, T, O]
    return PolicyTerms(
        q_phi_taken=gather_last(q_phi, actions),
        inter_target=losses.inter_q_target_discrete(pi, log_pi, q_phi_target.min(dim=0).values, alpha),
        policy_loss=losses.intra_option_policy_loss_discrete(
            pi, log_pi, q_phi.min(dim=0).values, alpha, batch[LOSS_MASK], weights
        ),
        entropy=-(pi * log_pi).sum(-1),
    )


def continuous_policy_terms_every_option(
    module, batch: dict[str, Any], fwd_out: dict[str, torch.Tensor], alpha_per_option: torch.Tensor, weights
) -> PolicyTerms:
    """:func:`continuous_policy_terms` for every option at every step, each on its own action sample.

    The critics give every option's Q for one action; each option's sample goes through them
    separately and only its own option's Q is kept (the diagonal).
    """
    critics = module.critics
    hidden, target_hidden = fwd_out[CRITIC_HIDDEN][:, :, :-1], fwd_out[TARGET_CRITIC_HIDDEN][:, :, :-1]
    sampled, log_pi_sampled = module.squashed_gaussian_sample(fwd_out[POLICY_OUT_EVERY_OPTION])  # [N, T, O, A]

    def own_option_q(network, trunk: torch.Tensor, frozen: bool = False) -> torch.Tensor:
        per_sample = trunk.unsqueeze(-2).expand(*trunk.shape[:-1], weights.shape[-1], trunk.shape[-1])
        return network.intra_q_continuous(per_sample, sampled, frozen=frozen).diagonal(dim1=-2, dim2=-1)

    with torch.no_grad():
        q_target_sampled = own_option_q(module.target_critics, target_hidden)
    q_frozen_sampled = own_option_q(critics, hidden, frozen=True)
    return PolicyTerms(
        q_phi_taken=critics.intra_q_continuous(hidden, batch[Columns.ACTIONS]),  # [2, N, T, O]
        inter_target=losses.inter_q_target_continuous(
            log_pi_sampled, q_target_sampled.min(dim=0).values, alpha_per_option
        ),
        policy_loss=losses.intra_option_policy_loss_continuous(
            log_pi_sampled, q_frozen_sampled.min(dim=0).values, alpha_per_option, batch[LOSS_MASK], weights
        ),
        entropy=-log_pi_sampled,
    )


class CoreValues(NamedTuple):
    """What both core-loss functions read beside the batch: values, temperatures, margins, rewards."""

    q_psi: torch.Tensor  # online inter-option twins at s_t and s_{t+1}, [2, N, T+1, O]
    q_psi_next_online: torch.Tensor  # their min at s_{t+1}, detached, [N, T, O]
    q_psi_next_target: torch.Tensor  # the target twins' min at s_{t+1}, [N, T, O]
    alpha_per_option: torch.Tensor  # [O], detached
    margin: torch.Tensor  # xi per option, [O], detached
    rewards: torch.Tensor  # the critics' rewards (a diversity bonus added), [N, T]
    interest_next: torch.Tensor | None  # I(s_{t+1}, .) with interest functions, else None


def in_use_option_core_terms(module, config, batch, fwd_out, values: CoreValues) -> dict[str, torch.Tensor]:
    """The critics', the policy's and beta's losses of the option in use at each step (thesis Algorithm 1)."""
    q_psi, q_psi_next_online, q_psi_next_target, alpha_per_option, margin, rewards, interest_next = values
    mask, options = batch[LOSS_MASK], batch[OPTIONS]
    alpha = alpha_per_option[options.long()]  # [N, T]
    q_psi_taken = gather_last(q_psi[:, :, :-1], options)  # [2, N, T]
    beta_next = gather_last(fwd_out[BETA_NEXT], options)
    policy_terms = discrete_policy_terms if module.discrete else continuous_policy_terms
    policy = policy_terms(module, batch, fwd_out, alpha)
    intra_target = intra_option_target(
        config, batch, beta_next, q_psi_next_target, alpha, policy.entropy, rewards, interest_next
    )
    return {
        INTER_Q_LOSS: losses.inter_q_loss(tuple(q_psi_taken), policy.inter_target, mask),
        INTRA_Q_LOSS: losses.intra_q_loss(tuple(policy.q_phi_taken), intra_target, mask),
        POLICY_LOSS: policy.policy_loss,
        TERMINATION_LOSS: losses.termination_loss(
            beta_next,
            gather_last(q_psi_next_online, options),
            configured_state_value(q_psi_next_online, config, interest_next),
            batch[Columns.TERMINATEDS],
            margin[options.long()],
            mask,
            normalize=config.normalize_termination_advantage,
        ),
        "inter_target": policy.inter_target,
        "intra_target": intra_target,
        "q_psi_taken": q_psi_taken,
        "q_phi_taken": policy.q_phi_taken,
        "entropy": policy.entropy,
        "beta_next": beta_next,
    }


def every_option_core_terms(module, config, batch, fwd_out, values: CoreValues) -> dict[str, torch.Tensor]:
    """The same losses for every option at every replayed step, the others weighted ``other_options_weight``.

    Intra-option learning (Sutton, Precup and Singh 1999): Q_phi(s, omega, a) is the value of the action
    taken under any option, so every option's critic learns from the step; each option's policy, inter-option
    value and beta learn at every replayed state, as SAC's losses do at any state. The option in use keeps its
    target (Q(lambda) along the behaviour with ``td_lambda``); the others take the one-step target (eq. 3.15),
    exact off-policy. Exact for OC; for SOC the other options' heads and betas read the recurrent and factored
    state the option in use made (``OptionPolicy.unroll_every_head``). Returned tensors other than the losses
    are the option in use's, for the metrics.
    """
    q_psi, q_psi_next_online, q_psi_next_target, alpha_per_option, margin, rewards, interest_next = values
    mask, options = batch[LOSS_MASK], batch[OPTIONS]
    weights = in_use_option_weights(options, module.num_options, config.other_options_weight).to(rewards.dtype)
    policy_terms = discrete_policy_terms_every_option if module.discrete else continuous_policy_terms_every_option
    policy = policy_terms(module, batch, fwd_out, alpha_per_option, weights)
    beta_next = fwd_out[BETA_NEXT]  # [N, T, O]
    shape = beta_next.shape
    terminated = batch[Columns.TERMINATEDS].unsqueeze(-1).expand(shape)
    target = losses.intra_q_target(
        rewards.unsqueeze(-1).expand(shape),
        terminated,
        config.gamma,
        beta_next.detach(),
        q_psi_next_target,
        configured_state_value(q_psi_next_target, config, interest_next).unsqueeze(-1).expand(shape),
    )
    beta_in_use = gather_last(beta_next, options)
    entropy_in_use = gather_last(policy.entropy, options)
    if config.td_lambda > 0:
        in_use_target = intra_option_target(
            config,
            batch,
            beta_in_use,
            q_psi_next_target,
            alpha_per_option[options.long()],
            entropy_in_use,
            rewards,
            interest_next,
        )
        target = target.scatter(-1, options.long().unsqueeze(-1), in_use_target.unsqueeze(-1))
    v_next_online = configured_state_value(q_psi_next_online, config, interest_next).unsqueeze(-1).expand(shape)
    return {
        INTER_Q_LOSS: losses.inter_q_loss(tuple(q_psi[:, :, :-1]), policy.inter_target, mask, weights),
        INTRA_Q_LOSS: losses.intra_q_loss(tuple(policy.q_phi_taken), target, mask, weights),
        POLICY_LOSS: policy.policy_loss,
        TERMINATION_LOSS: losses.termination_loss(
            beta_next,
            q_psi_next_online,
            v_next_online,
            terminated,
            margin.expand(shape),
            mask,
            normalize=config.normalize_termination_advantage,
            option_weights=weights,
        ),
        "inter_target": gather_last(policy.inter_target, options),
        "intra_target": gather_last(target, options),
        "q_psi_taken": gather_last(q_psi[:, :, :-1], options),
        "q_phi_taken": gather_last(policy.q_phi_taken, options),
        "entropy": entropy_in_use,
        "beta_next": beta_in_use,
    }


def soc_loss_terms(module, config, batch: dict[str, Any], fwd_out: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    """Every loss of thesis Algorithm 1 on one batch of sequences, with the tensors behind them.

    Targets come from the target critics alone (trunks and heads);
    the termination advantage from the online inter-option critics. With a
    learned temperature, ``alpha_loss`` is SAC's automatic-entropy loss per option;
    with a target option duration, ``margin_loss`` the dual loss of each option's xi; with
    ``option_diversity``, the discriminator's loss and the bonus it adds to the critics' rewards;
    with ``other_options_weight > 0``, the critics', policy's and beta's losses of every option.
    """
    mask, options = batch[LOSS_MASK], batch[OPTIONS]
    hidden, target_hidden = fwd_out[CRITIC_HIDDEN], fwd_out[TARGET_CRITIC_HIDDEN]  # [2, N, T+1, H]
    alpha_per_option = module.alpha(config.alpha)  # [O]
    margin_per_option = module.margin(config.termination_margin)  # [O]

    # Inter-option values at s_t and s_{t+1}: online and target twins [2, N, T+1, O].
    q_psi = module.critics.inter_q(hidden)
    q_psi_next_online = q_psi[:, :, 1:].min(dim=0).values.detach()  # [N, T, O]
    with torch.no_grad():
        q_psi_next_target = module.target_critics.inter_q(target_hidden[:, :, 1:]).min(dim=0).values

    # I(s_{t+1}, .) on the first online trunk's features, where an ended option's successor is chosen.
    interest_next = module.interest_of(hidden[0, :, 1:]) if module.learns_interest else None

    rewards = batch[Columns.REWARDS]
    diversity = {}
    if module.learns_diversity:
        # q(omega | s_t) on the first trunk's features, detached: the discriminator shapes no critic.
        logits = module.discriminator(hidden[0, :, :-1].detach())  # [N, T, O]
        bonus = losses.diversity_bonus(logits, options, module.option_diversity, mask)
        mean_bonus = masked_mean(bonus, mask)
        rewards = rewards + (bonus - mean_bonus if config.option_diversity_centred else bonus)
        diversity = {
            DISCRIMINATOR_LOSS: losses.option_discriminator_loss(logits, options, mask),
            OPTION_STATE_INFORMATION: mean_bonus / module.option_diversity,
        }
    core_terms = every_option_core_terms if config.other_options_weight > 0 else in_use_option_core_terms
    terms = {
        **core_terms(
            module,
            config,
            batch,
            fwd_out,
            CoreValues(
                q_psi,
                q_psi_next_online,
                q_psi_next_target,
                alpha_per_option.detach(),
                margin_per_option.detach(),
                rewards,
                interest_next,
            ),
        ),
        "alpha_per_option": alpha_per_option.detach(),
        "margin_per_option": margin_per_option.detach(),
        **diversity,
    }
    # beta(s_{t+1}, omega_t): the option in use at t, judged in the next state.
    beta_next = terms["beta_next"]
    if module.learns_interest:
        interest_probs_next = policy_over_options_probs(
            q_psi_next_online, config.option_selection, config.option_epsilon, config.option_temperature, interest_next
        )
        terms[INTEREST_LOSS] = losses.interest_loss(
            interest_probs_next,
            q_psi_next_online,
            beta_next,
            batch[Columns.TERMINATEDS],
            mask,
        )
        terms[MEAN_INTEREST] = masked_mean(interest_next.detach().mean(dim=-1), mask)
    if module.learns_alpha:
        log_alpha = module.temperature.log_alpha[options.long()]
        terms[ALPHA_LOSS] = losses.alpha_loss(log_alpha, -terms["entropy"], module.target_entropy, mask)
    if config.termination_prior_weight > 0:
        terms[TERMINATION_LOSS] = terms[TERMINATION_LOSS] + config.termination_prior_weight * (
            losses.termination_prior_kl(
                beta_next, 1.0 / module.target_option_duration, batch[Columns.TERMINATEDS], mask
            )
        )
    if module.learns_margin:
        terms[MARGIN_LOSS] = losses.margin_loss(
            margin_per_option[options.long()],
            beta_next,
            1.0 / module.target_option_duration,
            batch[Columns.TERMINATEDS],
            mask,
        )
    return terms


class SOCTorchLearner(TorchLearner):
    """Trains SOC's critics, intra-option policy and termination (thesis Algorithm 1)."""

    @override(TorchLearner)
    def build(self) -> None:
        check_learner_device(self.config)
        set_threads_in_learner_actor(self.config)
        super().build()
        self.module.foreach_module(
            lambda _, module: module.make_target_networks() if isinstance(module, TargetNetworkAPI) else None
        )

    @override(TorchLearner)
    def configure_optimizers_for_module(self, module_id: str, config=None) -> None:
        module = self._module[module_id]
        networks = dict(zip(COMPONENTS, (module.critics, module.policy, module.termination)))
        if module.learns_alpha:
            networks[ALPHA_COMPONENT] = module.temperature
        if module.learns_margin:
            networks[MARGIN_COMPONENT] = module.margins
        if module.learns_diversity:
            networks[DISCRIMINATOR_COMPONENT] = module.discriminator
        if module.learns_interest:
            networks[INTEREST_COMPONENT] = module.interest
        parameters = {component: self.get_parameters(network) for component, network in networks.items()}
        if config.selection_lr is not None:
            table = module.policy.core.option_table
            parameters["actor"] = [param for param in parameters["actor"] if param is not table]
            if config.selection_lr > 0:
                parameters[SELECTION_COMPONENT] = [table]
            else:
                table.requires_grad_(False)  # the ablation: the initial draw, never trained
        for component, params in parameters.items():
            self.register_optimizer(
                module_id=module_id,
                optimizer_name=component,
                optimizer=torch.optim.Adam(params, eps=config.adam_epsilon, foreach=True),
                params=params,
                lr_or_lr_schedule=config.component_lr(component),
            )

    @override(TorchLearner)
    def apply_gradients(self, gradients_dict: dict[str, torch.Tensor]) -> None:
        """RLlib's step, with one finiteness check over every gradient when all are finite.

        RLlib checks each gradient on its own, twice, each check a host sync: 84 of them for SOC's 42
        parameters, about 1.2 ms of an update against 0.1 ms for one ``_foreach_norm``. A gradient with a
        nan or inf (or a norm too large for its dtype) takes RLlib's own path, which zeroes the bad entries.
        """
        grads = [grad for grad in gradients_dict.values() if grad is not None]
        plain_steps = self._lr_scheduler_classes is None and self._grad_scalers is None and grads
        if not plain_steps or not bool(torch.isfinite(torch.stack(torch._foreach_norm(grads))).all()):
            super().apply_gradients(gradients_dict)
            return
        for param_id, grad in gradients_dict.items():
            self._params[param_id].grad = grad
        for module_id, optimizer_names in self._module_optimizers.items():
            for optimizer_name in optimizer_names:
                self.get_optimizer(module_id, optimizer_name).step()

    @override(TorchLearner)
    def compute_loss_for_module(
        self, *, module_id: str, config, batch: dict[str, Any], fwd_out: dict[str, torch.Tensor]
    ) -> torch.Tensor:
        module = self._module[module_id].unwrapped()
        terms = soc_loss_terms(module, config, batch, fwd_out)
        mask = batch[LOSS_MASK]
        metrics = {name: terms[name] for name in LOSS_NAMES if name in terms}
        metrics.update(
            {
                MEAN_INTER_Q: masked_mean(terms["q_psi_taken"][0].detach(), mask),
                MEAN_INTRA_Q: masked_mean(terms["q_phi_taken"][0].detach(), mask),
                POLICY_ENTROPY: masked_mean(terms["entropy"].detach(), mask),
                MEAN_BETA: masked_mean(terms["beta_next"].detach(), mask),
                ALPHA: terms["alpha_per_option"].mean(),
                TERMINATION_MARGIN: terms["margin_per_option"].mean(),
            }
        )
        for name in (OPTION_STATE_INFORMATION, MEAN_INTEREST):
            if name in terms:
                metrics[name] = terms[name]
        self.metrics.log_dict(metrics, key=module_id, window=1)
        return sum(terms[name] for name in LOSS_NAMES if name in terms)

    def reset_networks(self) -> None:
        """Every network from a fresh initialisation, its optimiser's moments cleared; alpha and xi kept.

        The fresh weights are those of a new module built from this one's spec (so every custom
        initialisation, e.g. ``termination_bias_init``, holds), copied into the existing parameters,
        which the optimisers keep referencing; the target critics restart equal to the critics.
        A frozen W^P (``selection_lr: 0``) is kept too: it is the run's one draw of the options'
        mechanism sets, which a reset would otherwise replace mid-run.
        """
        fresh_modules = MultiRLModuleSpec.from_module(self.module).build()
        kept_prefixes = tuple(KEPT_ON_RESET.values())
        if self.config.selection_lr == 0:
            kept_prefixes += (FROZEN_SELECTION_KEY,)
        for module_id, module in self.module._rl_modules.items():
            module = module.unwrapped()
            fresh_module = fresh_modules[module_id].unwrapped()
            fresh_module.make_target_networks()  # as the Learner did for this module: the two state dicts match
            fresh = fresh_module.state_dict()
            missing, unexpected = module.load_state_dict(
                {key: value for key, value in fresh.items() if not key.startswith(kept_prefixes)}, strict=False
            )
            if unexpected or not all(key.startswith(kept_prefixes) for key in missing):
                raise RuntimeError(
                    f"a fresh {module_id!r} module differs from the one it resets: {missing + unexpected}"
                )
            for online, target in module.get_target_network_pairs():
                target.load_state_dict(online.state_dict())
            for name, optimizer in self.get_optimizers_for_module(module_id):
                if name not in KEPT_ON_RESET:
                    optimizer.state.clear()

    @override(TorchLearner)
    def after_gradient_based_update(self, *, timesteps: dict[str, Any]) -> None:
        super().after_gradient_based_update(timesteps=timesteps)
        for module_id, module in self.module._rl_modules.items():
            module = module.unwrapped()
            for online, target in module.get_target_network_pairs():
                polyak_update(target.parameters(), online.parameters(), self.config.tau)
            selection = module.mechanism_selection()
            if selection is not None:
                _, active = selection
                for option, row in enumerate(active.tolist()):
                    for mechanism, is_active in enumerate(row):
                        self.metrics.log_value(
                            (module_id, active_mechanism_metric(option, mechanism)),
                            float(is_active),
                            window=1,
                        )
