"""SOC's Learner wiring: targets from the target critics alone, V_psi modes, the learned temperature."""

from __future__ import annotations

import math

import pytest
import torch
from ray.rllib.core.columns import Columns
from ray.rllib.core.learner.torch.torch_learner import TorchLearner
from test_soc_module import MINIGRID, batched_initial_state, build_module

from soc_rllib import OCConfig, SOCConfig
from soc_rllib.algorithms.soc import losses
from soc_rllib.algorithms.soc.columns import (
    ALPHA_LOSS,
    DISCRIMINATOR_LOSS,
    INTER_Q_LOSS,
    INTEREST_LOSS,
    INTRA_Q_LOSS,
    LOSS_MASK,
    MEAN_INTEREST,
    OPTION_STATE_INFORMATION,
    OPTIONS,
    POLICY_LOSS,
    SEQUENCE_LENGTHS,
    TERMINATION_LOSS,
)
from soc_rllib.algorithms.soc.soc_learner import configured_state_value, soc_loss_terms
from soc_rllib.envs import make_env

N, T = 4, 6


def random_batch(module, seed: int = 0) -> dict:
    generator = torch.Generator().manual_seed(seed)
    obs_shape = module.observation_space.shape
    return {
        Columns.OBS: torch.randint(0, 11, (N, T + 1, *obs_shape), generator=generator, dtype=torch.uint8),
        Columns.ACTIONS: torch.randint(0, module.action_space.n, (N, T), generator=generator),
        Columns.REWARDS: torch.rand(N, T, generator=generator),
        Columns.TERMINATEDS: torch.zeros(N, T, dtype=torch.bool),
        OPTIONS: torch.randint(0, module.num_options, (N, T), generator=generator),
        LOSS_MASK: torch.ones(N, T, dtype=torch.bool),
        SEQUENCE_LENGTHS: torch.full((N,), T),
        Columns.STATE_IN: batched_initial_state(module, N),
    }


def learner_module(config):
    module = build_module(type(config), MINIGRID, **{k: getattr(config, k) for k in TRAINING_KEYS})
    module.make_target_networks()
    return module


TRAINING_KEYS = ("target_entropy", "alpha", "option_value", "termination_bias_init")


def terms_of(module, config, batch):
    return soc_loss_terms(module, config, batch, module.forward_train(batch))


def perturb_heads(critics) -> None:
    with torch.no_grad():
        for head in (critics.inter_head, critics.intra_head):
            head.weight.add_(0.5)
            head.bias.add_(0.5)


@pytest.mark.parametrize("config_cls", [SOCConfig, OCConfig])
def test_targets_come_from_the_target_critics_heads_and_trunks_alone(config_cls):
    config = config_cls().environment(MINIGRID)
    module = learner_module(config)
    batch = random_batch(module)
    before = terms_of(module, config, batch)

    perturb_heads(module.critics)  # the online heads: the targets must not move
    online_moved = terms_of(module, config, batch)
    for name in ("inter_target", "intra_target"):
        torch.testing.assert_close(online_moved[name], before[name], rtol=0, atol=0)
    assert not torch.equal(online_moved["q_psi_taken"], before["q_psi_taken"]), "the online critic did move"

    perturb_heads(module.target_critics)  # the target heads: both targets must move
    target_moved = terms_of(module, config, batch)
    for name in ("inter_target", "intra_target"):
        assert (target_moved[name] - before[name]).abs().max() > 1e-3, name


def test_option_value_max_and_the_expectation_under_the_policy_over_options_by_hand():
    q = torch.tensor([[1.0, 2.0, 4.0]])
    greedy = SOCConfig().training(option_value="max")
    assert configured_state_value(q, greedy).item() == pytest.approx(4.0)
    epsilon = SOCConfig().training(option_value="policy", option_epsilon=0.3)
    # (1 - 0.3) * 4 + 0.3 * (1 + 2 + 4) / 3
    assert configured_state_value(q, epsilon).item() == pytest.approx(3.5)
    boltzmann = SOCConfig().training(option_value="policy", option_selection="boltzmann", option_temperature=2.0)
    weights = torch.softmax(q / 2.0, dim=-1)
    assert configured_state_value(q, boltzmann).item() == pytest.approx(float((weights * q).sum()))
    # Under the policy, the greedy option's termination advantage is positive: beta is pushed down.
    assert q[0, 2] - configured_state_value(q, epsilon) > 0


def test_learned_alpha_has_its_own_loss_and_scales_the_policy_loss():
    config = SOCConfig().environment(MINIGRID).training(target_entropy=0.1, alpha=0.05)
    module = learner_module(config)
    assert module.learns_alpha and module.target_entropy == pytest.approx(0.1)
    with torch.no_grad():
        module.temperature.log_alpha.copy_(torch.log(torch.tensor([0.05, 0.2, 1.0])))
    batch = random_batch(module)
    terms = terms_of(module, config, batch)

    # A near-uniform fresh policy has entropy ~log 7 > 0.1 nats: descent must lower every used alpha.
    module.zero_grad()
    terms[ALPHA_LOSS].backward(retain_graph=True)
    used = batch[OPTIONS].unique()
    assert (module.temperature.log_alpha.grad[used] > 0).all()
    assert all(p.grad is None or not p.grad.any() for p in module.policy.parameters()), "alpha loss trains alpha only"

    # The policy loss weighs each step's log pi by its own option's alpha, as a constant.
    module.zero_grad()
    terms[POLICY_LOSS].backward()
    assert module.temperature.log_alpha.grad is None or not module.temperature.log_alpha.grad.any()
    fwd = module.forward_train(batch)
    log_pi = torch.log_softmax(fwd["policy_out"], dim=-1)
    alpha = torch.tensor([0.05, 0.2, 1.0])[batch[OPTIONS]].unsqueeze(-1)
    q_phi = module.critics.intra_q_discrete(fwd["critic_hidden"][:, :, :-1]).min(dim=0).values
    q_phi = q_phi.gather(-2, batch[OPTIONS][..., None, None].expand(N, T, 1, q_phi.shape[-1])).squeeze(-2)
    by_hand = (log_pi.exp() * (alpha * log_pi - q_phi)).sum(-1).mean()
    assert terms[POLICY_LOSS].item() == pytest.approx(by_hand.item(), rel=1e-5)


def test_auto_target_entropy_and_fixed_alpha():
    auto = learner_module(SOCConfig().environment(MINIGRID).training(target_entropy="auto"))
    assert auto.target_entropy == pytest.approx(0.5 * math.log(7))
    assert torch.allclose(auto.alpha(0.0), torch.full((3,), 1e-3))  # starts from the config's alpha
    fixed_config = SOCConfig().environment(MINIGRID).training(alpha=0.02, target_entropy=None)
    fixed = learner_module(fixed_config)
    assert not fixed.learns_alpha and not hasattr(fixed, "temperature")
    assert torch.equal(fixed.alpha(0.02), torch.full((3,), 0.02))
    assert ALPHA_LOSS not in terms_of(fixed, fixed_config, random_batch(fixed))


def test_termination_bias_init_sets_the_initial_beta():
    config = SOCConfig().environment(MINIGRID)
    low = learner_module(config.copy().training(termination_bias_init=-3.0))
    default = learner_module(config)
    batch = random_batch(low)
    assert terms_of(low, config, batch)["beta_next"].mean() < 0.1  # sigmoid(-3) = 0.047, plus the weights' part
    assert 0.3 < terms_of(default, config, batch)["beta_next"].mean() < 0.7


def test_adam_epsilon_reaches_every_optimiser():
    assert SOCConfig().adam_epsilon == 1e-7
    learner = SOCConfig().environment(MINIGRID).training(adam_epsilon=1e-5).build_learner(env=make_env(MINIGRID))
    optimisers = dict(learner.get_optimizers_for_module("default_policy"))
    assert set(optimisers) == {"critic", "actor", "termination"}
    assert all(optimiser.param_groups[0]["eps"] == 1e-5 for optimiser in optimisers.values())


@pytest.mark.parametrize(
    "training, message",
    [
        ({"option_value": "mean"}, "option_value must be one of max, policy"),
        ({"target_entropy": "high"}, "target_entropy must be None, 'auto' or a finite number of nats"),
        ({"target_entropy": "auto", "alpha": 0.0}, "needs alpha > 0"),
        ({"td_lambda": 1.5}, r"td_lambda must be in \[0, 1\]"),
    ],
)
def test_validate_rejects_bad_temperature_and_value_settings(training, message):
    with pytest.raises(ValueError, match=message):
        SOCConfig().environment(MINIGRID).training(**training).validate()


def test_td_lambda_zero_is_the_thesis_target_and_lambda_carries_later_rewards_back():
    config = SOCConfig().environment(MINIGRID).training(td_lambda=0.0)
    module = learner_module(config)
    batch = random_batch(module)
    batch[Columns.REWARDS] = torch.zeros(N, T)
    batch[Columns.REWARDS][:, -1] = 1.0  # a reward at the last step only
    one_step = terms_of(module, config, batch)["intra_target"]
    lam = terms_of(module, config.copy().training(td_lambda=0.9), batch)["intra_target"]
    # The last step bootstraps from U alone either way; earlier steps see the reward only with lambda > 0.
    torch.testing.assert_close(lam[:, -1], one_step[:, -1])
    assert (lam[:, :-1] - one_step[:, :-1]).min() > 0.9 ** (T - 1) * 0.9 ** (T - 1) * 0.5


@pytest.mark.parametrize("config_cls", [SOCConfig, OCConfig])
def test_option_diversity_adds_its_bonus_to_the_rewards_and_trains_only_the_discriminator(config_cls):
    plain = config_cls().environment(MINIGRID).training(td_lambda=0.0)  # one-step targets: compared by hand
    diverse = plain.copy().training(option_diversity=0.1)
    module = build_module(config_cls, MINIGRID, option_diversity=0.1)
    module.make_target_networks()
    twin = build_module(config_cls, MINIGRID)  # the same networks, no discriminator
    twin.load_state_dict(module.state_dict(), strict=False)
    twin.make_target_networks()
    assert module.learns_diversity and not twin.learns_diversity
    batch = random_batch(module)
    terms = terms_of(module, diverse, batch)
    without = terms_of(twin, plain, batch)
    assert DISCRIMINATOR_LOSS not in without

    # One-step target: the bonus enters as reward, so the targets differ by it exactly.
    logits = module.discriminator(module.forward_train(batch)["critic_hidden"][0, :, :-1])
    bonus = losses.diversity_bonus(logits, batch[OPTIONS], 0.1, batch[LOSS_MASK])
    torch.testing.assert_close(terms["intra_target"] - without["intra_target"], bonus, rtol=1e-5, atol=1e-6)
    assert terms[OPTION_STATE_INFORMATION].item() == pytest.approx(float(bonus.mean() / 0.1), rel=1e-5)

    module.zero_grad()
    terms[DISCRIMINATOR_LOSS].backward(retain_graph=True)
    assert module.discriminator.weight.grad.abs().sum() > 0
    assert all(p.grad is None or not p.grad.any() for p in module.critics.parameters()), "features are detached"
    module.zero_grad()
    sum(terms[name] for name in (INTER_Q_LOSS, INTRA_Q_LOSS, POLICY_LOSS, TERMINATION_LOSS)).backward()
    assert module.discriminator.weight.grad is None or not module.discriminator.weight.grad.any()


@pytest.mark.parametrize("config_cls", [SOCConfig, OCConfig])
def test_a_centred_diversity_bonus_enters_the_rewards_less_its_batch_mean(config_cls):
    config = config_cls().environment(MINIGRID).training(td_lambda=0.0, option_diversity=0.1)
    module = build_module(config_cls, MINIGRID, option_diversity=0.1)
    module.make_target_networks()
    batch = random_batch(module)
    mask = batch[LOSS_MASK]
    mask[:, -2:] = False  # the mean is over valid steps only
    raw = terms_of(module, config, batch)
    centred = terms_of(module, config.copy().training(option_diversity_centred=True), batch)

    logits = module.discriminator(module.forward_train(batch)["critic_hidden"][0, :, :-1])
    bonus = losses.diversity_bonus(logits, batch[OPTIONS], 0.1, mask)
    mean = bonus[mask].mean()
    assert mean.abs() > 1e-3, "the batch's bonus has a mean for centring to take away"
    shift = centred["intra_target"] - raw["intra_target"]
    torch.testing.assert_close(shift, torch.full_like(shift, -mean.item()), rtol=1e-4, atol=1e-6)
    # What the run measures is unchanged: the information estimate is that of the raw bonus.
    assert centred[OPTION_STATE_INFORMATION].item() == pytest.approx(raw[OPTION_STATE_INFORMATION].item())


@pytest.mark.parametrize("config_cls", [SOCConfig, OCConfig])
def test_the_termination_prior_adds_its_weighted_kl_to_the_termination_loss_alone(config_cls):
    config = config_cls().environment(MINIGRID).training(target_option_duration=4.0)
    module = build_module(config_cls, MINIGRID, target_option_duration=4.0)
    module.make_target_networks()
    batch = random_batch(module)
    batch[Columns.TERMINATEDS][:, -1] = True  # no beta is learned at a terminal state
    plain = terms_of(module, config, batch)
    prior = terms_of(module, config.copy().training(termination_prior_weight=0.05), batch)
    kl = losses.termination_prior_kl(plain["beta_next"], 0.25, batch[Columns.TERMINATEDS], batch[LOSS_MASK])
    assert kl > 0
    assert prior[TERMINATION_LOSS].item() == pytest.approx(plain[TERMINATION_LOSS].item() + 0.05 * kl.item(), rel=1e-5)
    for name in (INTER_Q_LOSS, INTRA_Q_LOSS, POLICY_LOSS, "margin_loss"):
        assert prior[name].item() == pytest.approx(plain[name].item()), name


def test_the_termination_prior_needs_a_target_duration_above_one_step():
    with pytest.raises(ValueError, match="termination_prior_weight must be >= 0"):
        SOCConfig().environment(MINIGRID).training(termination_prior_weight=-1.0).validate()
    for duration in (None, 1):
        with pytest.raises(ValueError, match="needs target_option_duration > 1"):
            SOCConfig().environment(MINIGRID).training(
                termination_prior_weight=0.1, target_option_duration=duration
            ).validate()
    SOCConfig().environment(MINIGRID).training(termination_prior_weight=0.1, target_option_duration=4).validate()


@pytest.mark.parametrize("config_cls", [SOCConfig, OCConfig])
def test_interest_functions_weight_v_psi_and_train_only_the_interest_head(config_cls):
    plain = config_cls().environment(MINIGRID).training(td_lambda=0.0)  # one-step targets: compared by hand
    interested = plain.copy().training(interest_functions=True)
    module = build_module(config_cls, MINIGRID, interest_functions=True)
    module.make_target_networks()
    twin = build_module(config_cls, MINIGRID)  # the same networks, no interest
    twin.load_state_dict(module.state_dict(), strict=False)
    twin.make_target_networks()
    batch = random_batch(module)
    with torch.no_grad():  # options 1 and 2 of no interest anywhere: V_psi(s') is option 0's value
        module.interest.weight.zero_()
        module.interest.bias.copy_(torch.tensor([30.0, -30.0, -30.0]))
    terms = terms_of(module, interested, batch)
    without = terms_of(twin, plain, batch)
    assert INTEREST_LOSS not in without
    assert terms[MEAN_INTEREST].item() == pytest.approx(1 / 3, abs=1e-6)

    hidden = module.forward_train(batch)["critic_hidden"]
    with torch.no_grad():
        q_next_target = module.target_critics.inter_q(hidden[:, :, 1:]).min(dim=0).values  # targets equal online
    beta = terms["beta_next"].detach()
    # One-step target r + gamma ((1 - beta) Q(s', omega) + beta V(s')): the two differ by gamma beta (V_I - V).
    v_interest = q_next_target[..., 0]
    v_plain = configured_state_value(q_next_target, plain)
    expected = plain.gamma * beta * (v_interest - v_plain)
    assert expected.abs().max() > 1e-4, "the interest moves the target"
    torch.testing.assert_close(terms["intra_target"] - without["intra_target"], expected, rtol=1e-4, atol=1e-5)

    with torch.no_grad():  # at +-30 the sigmoid's gradient vanishes: the gradients are checked off saturation
        module.interest.bias.zero_()
    module.zero_grad()
    terms = terms_of(module, interested, batch)
    terms[INTEREST_LOSS].backward(retain_graph=True)
    assert module.interest.weight.grad.abs().sum() > 0
    others = [p for name, p in module.named_parameters() if not name.startswith("interest.")]
    assert all(p.grad is None or not p.grad.any() for p in others), "the interest loss trains the interest alone"
    module.zero_grad()
    sum(terms[name] for name in (INTER_Q_LOSS, INTRA_Q_LOSS, POLICY_LOSS, TERMINATION_LOSS)).backward()
    assert module.interest.weight.grad is None or not module.interest.weight.grad.any()


def test_interest_functions_need_two_options_and_a_bool():
    with pytest.raises(ValueError, match="need num_options >= 2"):
        SOCConfig().environment(MINIGRID).training(interest_functions=True, num_options=1).validate()
    with pytest.raises(ValueError, match="interest_functions must be True or False"):
        SOCConfig().environment(MINIGRID).training(interest_functions="yes").validate()
    with pytest.raises(ValueError, match="interest_lr"):
        SOCConfig().environment(MINIGRID).training(interest_functions=True, interest_lr=-1.0).validate()


def test_option_diversity_needs_two_options_and_a_non_negative_scale():
    with pytest.raises(ValueError, match="option_diversity must be >= 0"):
        SOCConfig().environment(MINIGRID).training(option_diversity=-0.1).validate()
    with pytest.raises(ValueError, match="needs num_options >= 2"):
        SOCConfig().environment(MINIGRID).training(option_diversity=0.1, num_options=1).validate()
    with pytest.raises(ValueError, match="option_diversity_centred must be"):
        SOCConfig().environment(MINIGRID).training(option_diversity=0.1, option_diversity_centred="yes").validate()


def _optimised(optimiser) -> list:
    return [param for group in optimiser.param_groups for param in group["params"]]


def test_selection_lr_gives_w_p_an_optimiser_of_its_own_and_zero_freezes_it():
    config = SOCConfig().environment(MINIGRID)
    default, own = (
        config.copy().training(selection_lr=lr).build_learner(env=make_env(MINIGRID)) for lr in (None, 0.01)
    )
    for learner in (default, own):
        table = learner.module["default_policy"].unwrapped().policy.core.option_table
        optimisers = dict(learner.get_optimizers_for_module("default_policy"))
        actor_has_table = any(param is table for param in _optimised(optimisers["actor"]))
        if learner is default:
            assert "selection" not in optimisers and actor_has_table
        else:
            assert not actor_has_table and _optimised(optimisers["selection"]) == [table]
            assert optimisers["selection"].param_groups[0]["lr"] == 0.01 != optimisers["actor"].param_groups[0]["lr"]

    frozen = config.copy().training(selection_lr=0.0).build_learner(env=make_env(MINIGRID))
    assert "selection" not in dict(frozen.get_optimizers_for_module("default_policy"))
    for learner in (default, frozen):
        module = learner.module["default_policy"].unwrapped()
        batch = random_batch(module)
        loss = learner.compute_loss_for_module(
            module_id="default_policy", config=learner.config, batch=batch, fwd_out=module.forward_train(batch)
        )
        loss.backward()
        table_grad = module.policy.core.option_table.grad
        if learner is frozen:
            assert table_grad is None, "no gradient reaches a frozen W^P"
        else:
            assert table_grad.abs().sum() > 0
        assert module.policy.core.value_proj.weight.grad.abs().sum() > 0, "the rest of the actor learns"


def test_a_network_reset_keeps_a_frozen_w_p_and_redraws_a_trained_one():
    config = SOCConfig().environment(MINIGRID)
    for lr in (0.0, None):
        learner = config.copy().training(selection_lr=lr).build_learner(env=make_env(MINIGRID))
        core = learner.module["default_policy"].unwrapped().policy.core
        table, values = core.option_table.detach().clone(), core.value_proj.weight.detach().clone()
        learner.reset_networks()
        assert not torch.equal(core.value_proj.weight, values), "the rest of the actor restarts"
        if lr == 0:
            assert torch.equal(core.option_table, table), "a frozen W^P is the run's one draw"
        else:
            assert not torch.equal(core.option_table, table), "a trained W^P restarts with the actor"


@pytest.mark.parametrize(
    "config, message",
    [
        (SOCConfig().training(selection_lr=-1e-3), "selection_lr must be"),
        (OCConfig().training(selection_lr=1e-3), "selection_lr=0.001 configures the RIM core"),
    ],
)
def test_validate_refuses_a_negative_selection_lr_and_one_without_mechanisms(config, message):
    with pytest.raises(ValueError, match=message):
        config.environment(MINIGRID).validate()


def _twin_learners():
    """Two SOC Learners with the same weights and optimiser states."""
    learners = []
    for _ in range(2):
        torch.manual_seed(0)
        learners.append(SOCConfig().environment(MINIGRID).build_learner(env=make_env(MINIGRID)))
    return learners


@pytest.mark.parametrize("poison", [None, float("nan"), float("inf")])
def test_one_finiteness_check_steps_as_rllibs_apply_gradients(poison):
    ours, rllibs = _twin_learners()
    generator = torch.Generator().manual_seed(1)
    for step in range(3):
        grads = [torch.randn(param.shape, generator=generator) for param in ours._params.values()]
        if poison is not None and step == 1:
            grads[0].view(-1)[0] = poison  # RLlib zeroes it and steps on the rest
        ours.apply_gradients({pid: grad.clone() for pid, grad in zip(ours._params, grads, strict=True)})
        TorchLearner.apply_gradients(
            rllibs, {pid: grad.clone() for pid, grad in zip(rllibs._params, grads, strict=True)}
        )
    for param, twin in zip(ours._params.values(), rllibs._params.values(), strict=True):
        assert torch.isfinite(param).all()
        assert torch.equal(param, twin)
