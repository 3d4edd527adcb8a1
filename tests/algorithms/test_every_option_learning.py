"""Every option learning from every replayed step (``other_options_weight``): the losses, targets and gradients."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from fast_config import fast_config
from ray.rllib.core import DEFAULT_MODULE_ID
from ray.rllib.core.columns import Columns
from test_soc_learner import MINIGRID, N, T, learner_module, random_batch, terms_of
from test_soc_module import batched_initial_state, build_module

from soc_rllib import OCConfig, SOCConfig
from soc_rllib.algorithms.soc.columns import (
    BETA_NEXT,
    CRITIC_HIDDEN,
    INTER_Q_LOSS,
    INTRA_Q_LOSS,
    LOSS_MASK,
    OPTIONS,
    POLICY_LOSS,
    SEQUENCE_LENGTHS,
    TARGET_CRITIC_HIDDEN,
    TERMINATION_LOSS,
)
from soc_rllib.algorithms.soc.soc_learner import (
    CoreValues,
    configured_state_value,
    every_option_core_terms,
    soc_loss_terms,
)

CORE_LOSSES = (INTER_Q_LOSS, INTRA_Q_LOSS, POLICY_LOSS, TERMINATION_LOSS)


def every_option_terms_with_weight(module, config, batch, weight: float) -> dict:
    """``every_option_core_terms`` called directly, so that a weight of 0 still takes the every-option path."""
    config = config.copy(copy_frozen=False)
    config.other_options_weight = weight
    fwd_out = module.forward_train(batch)
    q_psi = module.critics.inter_q(fwd_out[CRITIC_HIDDEN])
    with torch.no_grad():
        q_psi_next_target = module.target_critics.inter_q(fwd_out[TARGET_CRITIC_HIDDEN][:, :, 1:]).min(dim=0).values
    values = CoreValues(
        q_psi,
        q_psi[:, :, 1:].min(dim=0).values.detach(),
        q_psi_next_target,
        module.alpha(config.alpha).detach(),
        module.margin(config.termination_margin).detach(),
        batch[Columns.REWARDS],
        None,
    )
    return every_option_core_terms(module, config, batch, fwd_out, values)


@pytest.mark.parametrize("td_lambda", [0.0, 0.9])
@pytest.mark.parametrize("config_cls", [SOCConfig, OCConfig])
def test_with_no_weight_on_the_other_options_the_every_option_losses_are_the_thesis_ones(config_cls, td_lambda):
    config = config_cls().environment(MINIGRID).training(td_lambda=td_lambda, normalize_termination_advantage=True)
    module = learner_module(config)
    batch = random_batch(module)
    thesis = terms_of(module, config, batch)
    every = every_option_terms_with_weight(module, config, batch, 0.0)
    for name in (*CORE_LOSSES, "inter_target", "intra_target", "q_phi_taken", "entropy", "beta_next"):
        torch.testing.assert_close(every[name], thesis[name], rtol=1e-6, atol=1e-7, msg=name)


@pytest.mark.parametrize("config_cls", [SOCConfig, OCConfig])
def test_each_loss_is_the_option_in_uses_plus_the_weight_times_the_other_options(config_cls):
    # The weights are 1 for the option in use and w for the others, so a loss is linear in w.
    config = config_cls().environment(MINIGRID)
    module = learner_module(config)
    batch = random_batch(module)
    by_weight = {w: every_option_terms_with_weight(module, config, batch, w) for w in (0.0, 0.5, 1.0)}
    for name in CORE_LOSSES:
        expected = (by_weight[0.0][name] + by_weight[1.0][name]) / 2
        torch.testing.assert_close(by_weight[0.5][name], expected, rtol=1e-5, atol=1e-6, msg=name)
        assert (by_weight[1.0][name] - by_weight[0.0][name]).abs() > 1e-4, f"{name}: the other options add nothing"


def test_the_other_options_critics_regress_on_their_own_one_step_targets_by_hand():
    # OC, every option weighted 1, Q(lambda) for the option in use: the intra-option loss by hand.
    config = OCConfig().environment(MINIGRID).training(td_lambda=0.9)
    module = learner_module(config)
    batch = random_batch(module)
    batch[Columns.TERMINATEDS][0, 2] = True
    options = batch[OPTIONS].long()
    fwd_out = module.forward_train(batch)
    with torch.no_grad():
        q_psi_next = module.target_critics.inter_q(fwd_out[TARGET_CRITIC_HIDDEN][:, :, 1:]).min(dim=0).values
        q_phi = module.critics.intra_q_discrete(fwd_out[CRITIC_HIDDEN][:, :, :-1])  # [2, N, T, O, A]
    beta = fwd_out[BETA_NEXT].detach()  # [N, T, O]
    v_next = configured_state_value(q_psi_next, config).unsqueeze(-1)
    continues = (~batch[Columns.TERMINATEDS]).float().unsqueeze(-1)
    one_step = batch[Columns.REWARDS].unsqueeze(-1) + config.gamma * continues * (
        (1 - beta) * q_psi_next + beta * v_next
    )
    in_use_lambda_target = terms_of(module, config, batch)["intra_target"]  # the thesis path's, for omega_t
    target = one_step.scatter(-1, options.unsqueeze(-1), in_use_lambda_target.unsqueeze(-1))
    taken = batch[Columns.ACTIONS][:, :, None, None].expand(N, T, module.num_options, 1)
    q_taken = q_phi.gather(-1, taken.expand(2, *taken.shape)).squeeze(-1)  # [2, N, T, O]
    by_hand = sum((0.5 * (q_taken[i] - target) ** 2).sum(-1).mean() for i in range(2))

    every = every_option_terms_with_weight(module, config, batch, 1.0)
    torch.testing.assert_close(every[INTRA_Q_LOSS], by_hand, rtol=1e-5, atol=1e-6)


def gradients(module, loss: torch.Tensor) -> dict[str, torch.Tensor]:
    module.zero_grad(set_to_none=False)
    loss.backward()
    return {name: param.grad.clone() for name, param in module.named_parameters() if param.grad is not None}


@pytest.mark.parametrize("config_cls", [SOCConfig, OCConfig])
def test_only_a_weight_sends_gradient_to_the_heads_of_options_never_in_use(config_cls):
    config = config_cls().environment(MINIGRID)
    module = learner_module(config)
    batch = random_batch(module)
    batch[OPTIONS] = torch.zeros(N, T, dtype=torch.long)  # options 1 and 2 are never in use
    actions = module.action_space.n
    heads = {
        # parameter name -> the slice that belongs to options 1 and 2
        "policy.heads.weight": lambda g: g[1:],
        "termination.heads.weight": lambda g: g[1:],
        "critics.inter_head.weight": lambda g: g[..., 1:],
        "critics.intra_head.weight": lambda g: g[..., actions:],
    }
    for weight, expect_gradient in ((0.0, False), (0.3, True)):
        terms = every_option_terms_with_weight(module, config, batch, weight)
        grads = gradients(module, sum(terms[name] for name in CORE_LOSSES))
        for name, others in heads.items():
            reached = others(grads[name]).abs().max() > 0
            assert bool(reached) == expect_gradient, (name, weight)


@pytest.mark.parametrize("config_cls", [SOCConfig, OCConfig])
def test_continuous_actions_train_every_option_each_on_its_own_sample(config_cls):
    module = build_module(config_cls, "SparseReacher-v0")
    module.make_target_networks()
    config = config_cls().environment("SparseReacher-v0").training(other_options_weight=0.5)
    generator = torch.Generator().manual_seed(0)
    obs_size = module.observation_space.shape[0]
    batch = {
        Columns.OBS: torch.randn(N, T + 1, obs_size, generator=generator),
        Columns.ACTIONS: torch.rand(N, T, module.action_space.shape[0], generator=generator) * 2 - 1,
        Columns.REWARDS: torch.rand(N, T, generator=generator),
        Columns.TERMINATEDS: torch.zeros(N, T, dtype=torch.bool),
        OPTIONS: torch.zeros(N, T, dtype=torch.long),
        LOSS_MASK: torch.ones(N, T, dtype=torch.bool),
        SEQUENCE_LENGTHS: torch.full((N,), T),
        Columns.STATE_IN: batched_initial_state(module, N),
    }
    terms = soc_loss_terms(module, config, batch, module.forward_train(batch))
    assert terms["q_phi_taken"].shape == (2, N, T) and terms["entropy"].shape == (N, T)
    grads = gradients(module, terms[POLICY_LOSS])
    assert grads["policy.heads.weight"][1:].abs().max() > 0, "the other options' policies learn"
    assert "critics.intra_out.weight" not in grads or grads["critics.intra_out.weight"].abs().max() == 0, (
        "the policy loss trains no critic"
    )


@pytest.mark.parametrize(
    ("training", "message"),
    [
        ({"other_options_weight": 1.5}, r"other_options_weight must be in \[0, 1\]"),
        ({"other_options_weight": -0.1}, r"other_options_weight must be in \[0, 1\]"),
        ({"other_options_weight": 0.5, "option_diversity": 0.1}, "option_diversity=0.1 pays a reward for the option"),
    ],
)
def test_validate_refuses_a_weight_out_of_range_and_one_beside_the_diversity_bonus(training, message):
    with pytest.raises(ValueError, match=message):
        SOCConfig().environment(MINIGRID).training(**training).validate()


@pytest.mark.parametrize(("config_cls", "env"), [(SOCConfig, MINIGRID), (OCConfig, "SparseReacher-v0")])
def test_every_option_learning_trains_through_rllib(ray_session, config_cls, env):
    algo = fast_config(config_cls, env=env, other_options_weight=0.5).build_algo()
    try:
        result = algo.train()
        learner = result["learners"][DEFAULT_MODULE_ID]
        for key in ("inter_q_loss", "intra_q_loss", "policy_loss", "termination_loss"):
            assert np.isfinite(learner[key]), key
    finally:
        algo.stop()
