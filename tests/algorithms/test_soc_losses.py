"""Unit tests of the SOC losses (soc_rllib/algorithms/soc/losses.py).

Every expected value is worked out by hand on tiny inputs and written as a
literal, with the arithmetic in a comment, so a test cannot pass by repeating
the formula under test.
"""

from __future__ import annotations

import ast
import math
from pathlib import Path

import pytest
import torch

from soc_rllib.algorithms import target_networks, tensor_ops
from soc_rllib.algorithms.soc import losses as L
from soc_rllib.algorithms.soc import policy_over_options

T = torch.tensor


def close(actual: torch.Tensor, expected, atol: float = 1e-6) -> bool:
    return torch.allclose(actual, torch.as_tensor(expected, dtype=actual.dtype), atol=atol)


# --------------------------------------------------------------------------- #
# Module hygiene
# --------------------------------------------------------------------------- #


def imported_modules(module) -> set[str]:
    imported = set()
    for node in ast.walk(ast.parse(Path(module.__file__).read_text())):
        if isinstance(node, ast.Import):
            imported |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom):
            imported.add(node.module or "")
    return imported


def test_losses_module_imports_only_torch_and_its_tensor_helpers():
    plain = {"__future__", "collections.abc", "dataclasses", "torch"}
    for module in (L, policy_over_options, target_networks):
        assert imported_modules(module) <= plain | {tensor_ops.__name__}, imported_modules(module)
    assert imported_modules(tensor_ops) <= plain, imported_modules(tensor_ops)


# --------------------------------------------------------------------------- #
# masked_mean
# --------------------------------------------------------------------------- #


def test_masked_mean_excludes_padded_steps():
    x = T([1.0, 2.0, 3.0, 4.0])
    mask = T([True, True, False, True])
    # (1 + 2 + 4) / 3
    assert close(tensor_ops.masked_mean(x, mask), 7.0 / 3.0)
    # no mask: (1 + 2 + 3 + 4) / 4
    assert close(tensor_ops.masked_mean(x), 2.5)


def test_masked_mean_ignores_nan_in_padding_value_and_gradient():
    x = T([[1.0, float("nan")], [3.0, float("inf")]], requires_grad=True)
    mask = T([[True, False], [True, False]])
    out = tensor_ops.masked_mean(x, mask)
    # (1 + 3) / 2
    assert close(out, 2.0)
    out.backward()
    # d/dx of (x00 + x10) / 2: 0.5 on valid steps, exactly 0 on padded ones
    assert close(x.grad, [[0.5, 0.0], [0.5, 0.0]])


def test_masked_mean_all_padded_is_zero_not_nan():
    assert close(tensor_ops.masked_mean(T([5.0, 6.0]), T([False, False])), 0.0)


def test_masked_mean_rejects_float_mask_and_shape_mismatch():
    with pytest.raises(TypeError, match="boolean"):
        tensor_ops.masked_mean(T([1.0, 2.0]), T([1.0, 0.0]))
    with pytest.raises(ValueError, match="shape"):
        tensor_ops.masked_mean(T([1.0, 2.0]), T([[True, True]]))


# --------------------------------------------------------------------------- #
# Option values
# --------------------------------------------------------------------------- #


def test_option_values_greedy_is_max_over_options():
    q = T([[1.0, 3.0, 2.0], [0.0, -1.0, -2.0]])
    assert close(L.state_values(q), [3.0, 0.0])


def test_option_values_expectation_under_given_option_probs():
    q = T([[1.0, 3.0, 2.0], [0.0, -1.0, -2.0]])
    probs = T([[0.5, 0.5, 0.0], [0.0, 0.0, 1.0]])
    # row 0: 0.5*1 + 0.5*3 = 2; row 1: 1*(-2) = -2
    assert close(L.state_values(q, probs), [2.0, -2.0])


# --------------------------------------------------------------------------- #
# Intra-option Q (eq. 3.15)
# --------------------------------------------------------------------------- #


def test_intra_q_target_by_hand_truncated_bootstraps_terminated_does_not():
    reward = T([1.0, 1.0, 1.0])
    # step 0: an ordinary step; step 1: a time-limit truncation (NOT a termination,
    # so terminated=False); step 2: a true termination
    terminated = T([False, False, True])
    beta_next = T([0.25, 1.0, 0.25])
    q_bar_next = T([2.0, 2.0, 2.0])
    v_next = T([4.0, 4.0, 4.0])
    y = L.intra_q_target(reward, terminated, 0.5, beta_next, q_bar_next, v_next)
    # step 0: 1 + 0.5 * (0.75*2 + 0.25*4) = 1 + 0.5*2.5 = 2.25
    # step 1: 1 + 0.5 * (0*2 + 1*4)       = 1 + 2       = 3.0   (bootstraps)
    # step 2: 1 + 0.5 * 0 * (...)                         = 1.0   (cut)
    assert close(y, [2.25, 3.0, 1.0])


def test_intra_q_target_accepts_float_terminated():
    zeros = T([0.0, 0.0])
    y = L.intra_q_target(zeros, T([0.0, 1.0]), 0.9, zeros, T([10.0, 10.0]), zeros)
    # 0 + 0.9*10 = 9; terminated -> 0
    assert close(y, [9.0, 0.0])


def test_intra_q_target_is_detached():
    reward, beta, q_bar, v = (T([x], requires_grad=True) for x in (1.0, 0.5, 2.0, 3.0))
    y = L.intra_q_target(reward, T([False]), 0.9, beta, q_bar, v)
    assert not y.requires_grad
    assert y.grad_fn is None


def test_intra_q_target_rejects_broadcasting_shapes():
    with pytest.raises(ValueError, match="shape"):
        ones = T([1.0, 1.0])
        L.intra_q_target(ones, T([False, False]), 0.9, T([[0.5], [0.5]]), ones, ones)


def test_intra_q_loss_by_hand_sum_over_twins():
    q1 = T([1.0, 2.0])
    q2 = T([3.0, 0.0])
    y = T([0.0, 1.0])
    # twin 1: mean(0.5*(1-0)^2, 0.5*(2-1)^2) = mean(0.5, 0.5) = 0.5
    # twin 2: mean(0.5*(3-0)^2, 0.5*(0-1)^2) = mean(4.5, 0.5) = 2.5
    assert close(L.intra_q_loss((q1, q2), y), 3.0)


def test_intra_q_loss_twins_share_one_target():
    """Would fail if twin 2 were regressed on twin 1's prediction (the public code's defect)."""
    q1 = T([1.0, 2.0], requires_grad=True)
    q2 = T([3.0, 0.0], requires_grad=True)
    y = T([0.0, 1.0])
    loss = L.intra_q_loss([q1, q2], y)
    # shared target: 0.5 + 2.5 = 3.0; twin 2 on twin 1 would give
    # 0.5 + mean(0.5*(3-1)^2, 0.5*(0-2)^2) = 0.5 + 2.0 = 2.5
    assert close(loss, 3.0)
    loss.backward()
    # d/dq2 = (q2 - y) / B = [(3-0)/2, (0-1)/2]; q1 is a leaf with its own target only:
    # d/dq1 = (q1 - y) / B = [0.5, 0.5] (with twin 1 as twin 2's target it would be [-0.5, -1.5])
    assert close(q2.grad, [1.5, -0.5])
    assert close(q1.grad, [0.5, 0.5])


def test_intra_q_loss_mask_excludes_padding():
    q1 = T([1.0, 100.0])
    q2 = T([3.0, -100.0])
    y = T([0.0, 0.0])
    # only step 0 counts: 0.5*1 + 0.5*9 = 5
    assert close(L.intra_q_loss((q1, q2), y, T([True, False])), 5.0)


def test_intra_q_loss_does_not_train_the_target():
    q = T([1.0], requires_grad=True)
    y = T([3.0], requires_grad=True)
    L.intra_q_loss((q,), y).backward()
    assert y.grad is None
    # d/dq 0.5 (1 - 3)^2 = -2
    assert close(q.grad, [-2.0])


def test_twin_losses_reject_bare_tensor_and_shape_mismatch():
    with pytest.raises(TypeError, match="unbind"):
        L.intra_q_loss(T([[1.0, 2.0], [3.0, 4.0]]), T([0.0, 0.0]))
    with pytest.raises(ValueError, match="shape"):
        L.inter_q_loss((T([[1.0], [2.0]]), T([[1.0], [2.0]])), T([0.0, 0.0]))


# --------------------------------------------------------------------------- #
# Inter-option Q (eqs. 3.14, 3.19)
# --------------------------------------------------------------------------- #

LN_HALF = math.log(0.5)  # -0.693147...
LN_QUARTER = math.log(0.25)  # -1.386294...
LN_3_QUARTERS = math.log(0.75)  # -0.287682...


def _discrete_policy(requires_grad: bool = False):
    pi = T([[0.5, 0.5], [0.25, 0.75]], requires_grad=requires_grad)
    log_pi = T([[LN_HALF, LN_HALF], [LN_QUARTER, LN_3_QUARTERS]], requires_grad=requires_grad)
    q = T([[1.0, 3.0], [2.0, 6.0]], requires_grad=requires_grad)
    return pi, log_pi, q


def test_inter_q_target_discrete_by_hand():
    pi, log_pi, q_min = _discrete_policy()
    target = L.inter_q_target_discrete(pi, log_pi, q_min, 0.1)
    # row 0: 0.5*(1 - 0.1 ln .5) + 0.5*(3 - 0.1 ln .5) = 2 - 0.1*(-0.693147) = 2.0693147
    # row 1: 0.25*(2 - 0.1*(-1.386294)) + 0.75*(6 - 0.1*(-0.287682))
    #      = 0.25*2.1386294 + 0.75*6.0287682 = 0.5346574 + 4.5215762 = 5.0562336
    assert close(target, [2.0693147, 5.0562336], atol=1e-5)
    # alpha = 0: plain expectation 0.5*1 + 0.5*3 = 2; 0.25*2 + 0.75*6 = 5
    assert close(L.inter_q_target_discrete(pi, log_pi, q_min, 0.0), [2.0, 5.0])


def test_inter_q_target_discrete_is_detached_and_takes_tensor_alpha():
    pi, log_pi, q_min = _discrete_policy(requires_grad=True)
    log_alpha = T(math.log(0.1), requires_grad=True)
    target = L.inter_q_target_discrete(pi, log_pi, q_min, log_alpha.exp())
    assert not target.requires_grad
    assert close(target, [2.0693147, 5.0562336], atol=1e-5)


def test_inter_q_target_continuous_by_hand():
    log_pi = T([-1.0, 0.5], requires_grad=True)
    q_min = T([2.0, 3.0], requires_grad=True)
    target = L.inter_q_target_continuous(log_pi, q_min, 0.2)
    # 2 - 0.2*(-1) = 2.2; 3 - 0.2*0.5 = 2.9
    assert close(target, [2.2, 2.9])
    assert not target.requires_grad


def test_inter_q_loss_by_hand_shared_target():
    q1 = T([2.0, 0.0], requires_grad=True)
    q2 = T([4.0, 0.0], requires_grad=True)
    target = T([3.0, 0.0])
    mask = T([True, False])
    loss = L.inter_q_loss((q1, q2), target, mask)
    # step 0 only: 0.5*(2-3)^2 + 0.5*(4-3)^2 = 1.0
    # (twin 2 on twin 1's prediction would give 0.5 + 0.5*(4-2)^2 = 2.5)
    assert close(loss, 1.0)
    loss.backward()
    # d/dq1 = 2-3 = -1, d/dq2 = 4-3 = +1 on the valid step, 0 on the padded one
    assert close(q1.grad, [-1.0, 0.0])
    assert close(q2.grad, [1.0, 0.0])


# --------------------------------------------------------------------------- #
# Intra-option policy (eqs. 3.17, 3.20)
# --------------------------------------------------------------------------- #


def test_intra_option_policy_loss_discrete_by_hand():
    pi, log_pi, q_min = _discrete_policy()
    loss = L.intra_option_policy_loss_discrete(pi, log_pi, q_min, 0.1)
    # row 0: 0.5*(0.1 ln .5 - 1) + 0.5*(0.1 ln .5 - 3) = -0.0693147 - 2 = -2.0693147
    # row 1: 0.25*(0.1*(-1.386294) - 2) + 0.75*(0.1*(-0.287682) - 6) = -5.0562336
    # mean: (-2.0693147 - 5.0562336) / 2 = -3.5627742
    assert close(loss, -3.5627742, atol=1e-5)
    masked = L.intra_option_policy_loss_discrete(pi, log_pi, q_min, 0.1, T([True, False]))
    assert close(masked, -2.0693147, atol=1e-5)


def test_intra_option_policy_loss_discrete_gives_no_grad_to_q():
    pi, log_pi, q_min = _discrete_policy(requires_grad=True)
    log_alpha = T(math.log(0.1), requires_grad=True)
    L.intra_option_policy_loss_discrete(pi, log_pi, q_min, log_alpha.exp()).backward()
    assert q_min.grad is None
    assert log_alpha.grad is None  # alpha is a constant in the policy loss
    # d/dlog_pi = alpha * pi / B: row 0: 0.1*0.5/2 = 0.025; row 1: 0.1*0.25/2, 0.1*0.75/2
    assert close(log_pi.grad, [[0.025, 0.025], [0.0125, 0.0375]])
    # d/dpi = (alpha log pi - q) / B, row 0:
    # (0.1*(-0.693147) - 1)/2 = -0.5346574, (0.1*(-0.693147) - 3)/2 = -1.5346574
    assert close(pi.grad[0], [-0.5346574, -1.5346574], atol=1e-5)


def test_intra_option_policy_loss_continuous_by_hand_and_grad_flows_through_q():
    log_pi = T([-1.0, 0.5], requires_grad=True)
    q_min = T([2.0, 3.0], requires_grad=True)
    loss = L.intra_option_policy_loss_continuous(log_pi, q_min, 0.2)
    # mean(0.2*(-1) - 2, 0.2*0.5 - 3) = mean(-2.2, -2.9) = -2.55
    assert close(loss, -2.55)
    loss.backward()
    # Q is NOT detached (the reparameterised action gets its gradient through it)
    assert close(q_min.grad, [-0.5, -0.5])
    assert close(log_pi.grad, [0.1, 0.1])


def test_intra_option_policy_loss_continuous_reaches_reparameterised_action():
    # a~ = mu + sigma*eps, Q(a~) = -(a~ - 1)^2, log pi treated as 0: loss = (a~ - 1)^2
    mu = T([0.0], requires_grad=True)
    action = mu + 1.0 * T([0.5])
    q = -((action - 1.0) ** 2)
    L.intra_option_policy_loss_continuous(torch.zeros(1), q, 0.0).backward()
    # d/dmu (mu + 0.5 - 1)^2 at mu=0: 2*(-0.5) = -1
    assert close(mu.grad, [-1.0])


# --------------------------------------------------------------------------- #
# Termination (eq. 3.18)
# --------------------------------------------------------------------------- #


def _termination_inputs():
    beta = T([0.5, 0.2, 0.9], requires_grad=True)
    q_next = T([1.0, 3.0, 2.0], requires_grad=True)
    v_next = T([3.0, 3.0, 5.0], requires_grad=True)
    terminated = T([False, False, True])
    return beta, q_next, v_next, terminated


def test_termination_loss_by_hand():
    beta, q_next, v_next, terminated = _termination_inputs()
    # advantages Q - V: [-2, 0, -3]; step 2 terminal -> 0
    # mean(0.5*(-2), 0.2*0, 0) = -1/3
    assert close(L.termination_loss(beta, q_next, v_next, terminated), -1.0 / 3.0)
    # margin 0.5: adv + xi = [-1.5, 0.5, -2.5] -> mean(-0.75, 0.1, 0) = -0.65/3
    assert close(L.termination_loss(beta, q_next, v_next, terminated, margin=0.5), -0.65 / 3.0)
    # mask out step 2: mean over 2 valid steps: (-1 + 0) / 2
    mask = T([True, True, False])
    assert close(L.termination_loss(beta, q_next, v_next, terminated, 0.0, mask), -0.5)


def test_termination_loss_gradient_reaches_only_beta():
    beta, q_next, v_next, terminated = _termination_inputs()
    L.termination_loss(beta, q_next, v_next, terminated).backward()
    assert q_next.grad is None
    assert v_next.grad is None
    # d/dbeta = (Q - V) * (1 - terminated) / 3 = [-2/3, 0, 0]
    assert close(beta.grad, [-2.0 / 3.0, 0.0, 0.0])
    # gradient descent raises beta of the option with negative advantage
    assert beta.grad[0] < 0


def test_termination_loss_with_option_values_from_q_psi():
    # Q_psi(s', .) = [1, 4]; the acting option is 0: A = 1 - max(1, 4) = -3
    q_psi_next = T([[1.0, 4.0]])
    v_next = L.state_values(q_psi_next)
    beta = T([0.1])
    # 0.1 * (-3) = -0.3
    assert close(L.termination_loss(beta, q_psi_next[:, 0], v_next, T([False])), -0.3)


def test_termination_loss_takes_a_margin_per_step_and_sends_it_no_gradient():
    beta, q_next, v_next, terminated = _termination_inputs()
    margin = T([0.5, -1.0, 2.0], requires_grad=True)
    # adv + xi = [-1.5, -1.0, -1.0]; step 2 terminal -> mean(0.5*-1.5, 0.2*-1.0, 0) = -0.95/3
    loss = L.termination_loss(beta, q_next, v_next, terminated, margin=margin)
    assert close(loss, -0.95 / 3.0)
    loss.backward()
    assert margin.grad is None  # a learned xi is trained by margin_loss alone


# --------------------------------------------------------------------------- #
# Learned termination margin
# --------------------------------------------------------------------------- #


def test_margin_loss_by_hand_raises_xi_where_beta_fires_above_the_target_rate():
    xi = T([0.1, 0.2], requires_grad=True)
    options = torch.tensor([0, 1, 1])
    beta = T([0.5, 0.1, 0.9], requires_grad=True)
    terminated = T([False, False, True])  # no beta is learned at a terminal state
    loss = L.margin_loss(xi[options], beta, target_rate=0.2, terminated=terminated)
    # per step -xi (beta - 0.2): [-0.1*0.3, -0.2*-0.1, 0] -> mean (-0.03 + 0.02 + 0) / 3
    assert close(loss, -0.01 / 3.0)
    loss.backward()
    # d/dxi_0 = -0.3/3 (descent raises xi_0: option 0 ends too often); d/dxi_1 = +0.1/3 (lowers xi_1)
    assert close(xi.grad, [-0.1, 0.1 / 3.0])
    assert beta.grad is None


def test_termination_prior_kl_by_hand():
    beta = T([0.5, 0.25, 0.9])
    terminated = T([False, False, True])  # no beta is learned at a terminal state
    loss = L.termination_prior_kl(beta, 0.25, terminated)
    # KL(0.5 || 0.25) = 0.5 ln(0.5/0.25) + 0.5 ln(0.5/0.75); KL(0.25 || 0.25) = 0; the terminal step counts 0
    assert close(loss, (0.5 * math.log(2.0) + 0.5 * math.log(2.0 / 3.0)) / 3.0)
    mask = T([True, False, False])
    assert close(L.termination_prior_kl(beta, 0.25, terminated, mask), 0.5 * math.log(2.0) + 0.5 * math.log(2.0 / 3.0))


def test_termination_loss_with_the_prior_has_its_optimum_between_0_and_1():
    # Per state: beta A + c KL(beta || r) is minimised at beta = sigmoid(logit(r) - A / c), where eq. 3.18
    # alone sends beta to 0 (A > 0) or 1 (A < 0).
    advantage, rate, weight = T([-0.05, 0.0, 0.02, 0.05]), 0.25, 0.02
    logits = torch.zeros(4, requires_grad=True)
    optimiser = torch.optim.Adam([logits], lr=0.05)
    terminated = torch.zeros(4, dtype=torch.bool)
    for _ in range(3000):
        optimiser.zero_grad()
        beta = torch.sigmoid(logits)
        loss = L.termination_loss(beta, advantage, torch.zeros(4), terminated) + weight * L.termination_prior_kl(
            beta, rate, terminated
        )
        loss.backward()
        optimiser.step()
    expected = torch.sigmoid(torch.logit(T(rate)) - advantage / weight)
    torch.testing.assert_close(torch.sigmoid(logits).detach(), expected, atol=1e-3, rtol=0)
    assert 0.01 < expected.min() and expected.max() < 0.95 and expected[1] == pytest.approx(rate)


# --------------------------------------------------------------------------- #
# Learned alpha
# --------------------------------------------------------------------------- #


def test_alpha_loss_continuous_by_hand():
    log_alpha = T(math.log(2.0), requires_grad=True)
    log_pi = T([-1.0, -3.0], requires_grad=True)
    loss = L.alpha_loss(log_alpha, log_pi, target_entropy=1.0)
    # log_pi + H = [0, -2], mean -1; loss = -ln 2 * (-1) = ln 2
    assert close(loss, math.log(2.0))
    loss.backward()
    # d/dlog_alpha = -mean(log_pi + H) = 1 > 0: entropy 2 above target 1 -> alpha decreases
    assert close(log_alpha.grad, 1.0)
    assert log_pi.grad is None


def test_alpha_loss_per_option_alpha_over_valid_steps():
    log_alpha = T([0.0, 0.0, 0.0], requires_grad=True)  # one log alpha per step's option
    expected_log_pi = T([LN_HALF, -2.0, 100.0])  # discrete: sum_a pi(a) log pi(a)
    L.alpha_loss(log_alpha, expected_log_pi, target_entropy=0.5, mask=T([True, True, False])).backward()
    # grad_i = -(E[log pi]_i + 0.5) / 2 valid steps: -(-0.693147 + 0.5) / 2 = 0.096574, -(-2 + 0.5) / 2 = 0.75
    assert close(log_alpha.grad, [0.0965736, 0.75, 0.0], atol=1e-6)


# --------------------------------------------------------------------------- #
# Q(lambda) targets along sequences
# --------------------------------------------------------------------------- #


def _lambda_inputs():
    reward = torch.tensor([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0]])
    terminated = torch.tensor([[False, False, True], [False, False, False]])
    u_next = torch.tensor([[0.5, 0.6, 0.9], [0.2, 0.3, 0.4]])
    valid = torch.tensor([[True, True, True], [True, True, False]])  # row 1: last step is padding
    return reward, terminated, u_next, valid


def test_lambda_returns_zero_is_the_one_step_target():
    reward, terminated, u_next, valid = _lambda_inputs()
    bonus = torch.full_like(reward, 0.3)  # unused when lambda is 0
    one_step = L.intra_q_target(reward, terminated, 0.9, torch.zeros_like(reward), u_next, u_next)
    torch.testing.assert_close(L.lambda_returns(reward, terminated, 0.9, u_next, bonus, valid, 0.0), one_step)


def test_lambda_returns_by_hand_termination_padding_and_soft_bonus():
    reward, terminated, u_next, valid = _lambda_inputs()
    bonus = torch.tensor([[0.1, 0.2, 0.0], [0.05, 0.0, 0.0]])  # b at index t belongs to step t+1
    returns = L.lambda_returns(reward, terminated, 0.9, u_next, bonus, valid, 0.5)
    # Row 0: G2 = 1 (terminated); G1 = 0.9 (0.5 * 0.9 + 0.5 (1 + 0.2)); G0 = 0.9 (0.5 * 0.5 + 0.5 (G1 + 0.1)).
    g1 = 0.9 * (0.5 * 0.6 + 0.5 * (1.0 + 0.2))
    g0 = 0.9 * (0.5 * 0.5 + 0.5 * (g1 + 0.1))
    # Row 1: step 2 is padding, so G1 bootstraps from U alone: 1 + 0.9 * 0.3.
    h1 = 1.0 + 0.9 * 0.3
    h0 = 0.9 * (0.5 * 0.2 + 0.5 * (h1 + 0.05))
    expected = torch.tensor([[g0, g1, 1.0], [h0, h1, 0.0 + 0.9 * 0.4]])
    torch.testing.assert_close(returns, expected)


def test_lambda_returns_one_is_the_discounted_sum_to_the_sequence_end():
    reward, terminated, u_next, valid = _lambda_inputs()
    returns = L.lambda_returns(reward, terminated, 0.9, u_next, torch.zeros_like(reward), valid, 1.0)
    torch.testing.assert_close(returns[0], torch.tensor([0.81, 0.9, 1.0]))
    torch.testing.assert_close(returns[1, :2], torch.tensor([0.9 * (1 + 0.9 * 0.3), 1 + 0.9 * 0.3]))
    with pytest.raises(ValueError, match=r"`lam` must be in \[0, 1\]"):
        L.lambda_returns(reward, terminated, 0.9, u_next, torch.zeros_like(reward), valid, 1.5)


def test_termination_loss_normalized_puts_the_margin_in_units_of_the_advantage_spread():
    beta = torch.tensor([0.5, 0.5, 0.5, 0.5], requires_grad=True)
    q = torch.tensor([0.0, 0.0, 0.0, 0.0])
    v = torch.tensor([0.01, 0.03, 0.01, 0.03])  # advantages -0.01, -0.03: mean -0.02, std 0.01
    terminated = torch.zeros(4, dtype=torch.bool)
    loss = L.termination_loss(beta, q, v, terminated, margin=0.5, normalize=True)
    advantage = torch.tensor([-1.0, -3.0, -1.0, -3.0])  # A / std(A)
    assert loss.item() == pytest.approx((0.5 * (advantage + 0.5)).mean().item(), rel=1e-3)
    # Scaling every value leaves the normalised loss unchanged; the raw loss scales with it.
    scaled = L.termination_loss(beta, 10 * q, 10 * v, terminated, margin=0.5, normalize=True)
    assert scaled.item() == pytest.approx(loss.item(), rel=1e-3)
    raw = L.termination_loss(beta, q, v, terminated, margin=0.0)
    assert L.termination_loss(beta, 10 * q, 10 * v, terminated, margin=0.0).item() == pytest.approx(10 * raw.item())


# --------------------------------------------------------------------------- #
# Option diversity
# --------------------------------------------------------------------------- #


def test_option_discriminator_loss_by_hand_over_valid_steps():
    logits = T([[0.0, 0.0], [math.log(3.0), 0.0], [5.0, -5.0]], requires_grad=True)
    options = torch.tensor([1, 0, 1])
    # -log q: ln 2, -ln(3/4); the third step is padding
    loss = L.option_discriminator_loss(logits, options, mask=T([True, True, False]))
    assert close(loss, (math.log(2.0) - math.log(0.75)) / 2.0)
    loss.backward()
    assert close(logits.grad[2], [0.0, 0.0])  # padding sends no gradient


def test_diversity_bonus_by_hand_pays_options_the_state_tells_apart():
    # Three valid steps, options [0, 0, 1]: p = [2/3, 1/3]; the fourth step (option 1) is padding.
    logits = T([[math.log(3.0), 0.0], [0.0, 0.0], [0.0, math.log(9.0)], [0.0, 0.0]], requires_grad=True)
    options = torch.tensor([0, 0, 1, 1])
    bonus = L.diversity_bonus(logits, options, scale=0.5, mask=T([True, True, True, False]))
    # q(omega_t | s_t) = [3/4, 1/2, 9/10, 1/2]; bonus = 0.5 (log q - log p)
    expected = [0.5 * math.log(0.75 / (2 / 3)), 0.5 * math.log(0.5 / (2 / 3)), 0.5 * math.log(0.9 / (1 / 3))]
    assert close(bonus[:3], expected)
    assert not bonus.requires_grad  # a reward, not a loss


@pytest.mark.parametrize("case", ["one option everywhere", "options alike everywhere"])
def test_diversity_bonus_is_zero_where_the_options_do_not_divide_the_states(case):
    if case == "one option everywhere":
        logits, options = T([[9.0, -9.0, -9.0]] * 4), torch.zeros(4, dtype=torch.long)
        atol = 1e-3  # q is 1 - 2e-8, p is 1
    else:
        logits, options = torch.zeros(4, 2), torch.tensor([0, 1, 0, 1])
        atol = 1e-6  # q = p = 1/2
    assert close(L.diversity_bonus(logits, options, scale=1.0), [0.0] * 4, atol=atol)


def test_interest_loss_by_hand_and_its_gradient_reaches_only_the_interest():
    logits = torch.tensor([[0.0, 0.0], [1.0, -1.0]], requires_grad=True)
    pi_omega = torch.tensor([[0.5, 0.5], [0.9, 0.1]])
    q_next = torch.tensor([[1.0, 3.0], [2.0, 0.0]], requires_grad=True)
    beta_next = torch.tensor([0.5, 1.0], requires_grad=True)
    terminated = torch.tensor([False, False])
    probs = policy_over_options.interest_weighted_probs(pi_omega, torch.sigmoid(logits))
    loss = L.interest_loss(probs, q_next, beta_next, terminated)
    # Row 0: equal interest, pi_I = (0.5, 0.5), value 2, weight beta 0.5. Row 1: weights 0.9 s(1), 0.1 s(-1).
    s1, s_1 = 1 / (1 + math.exp(-1)), 1 / (1 + math.exp(1))
    p0 = 0.9 * s1 / (0.9 * s1 + 0.1 * s_1)
    assert loss.item() == pytest.approx(-(0.5 * 2.0 + 1.0 * 2.0 * p0) / 2, rel=1e-6)
    loss.backward()
    assert logits.grad[1, 0] < 0 < logits.grad[1, 1], "descent raises the interest of the better option"
    assert q_next.grad is None and beta_next.grad is None, "values and beta are held constant"


def test_interest_loss_skips_terminal_next_states_and_padding():
    probs = torch.tensor([[0.5, 0.5], [0.2, 0.8], [1.0, 0.0]])
    q_next = torch.tensor([[1.0, 1.0], [5.0, 5.0], [7.0, 0.0]])
    beta_next = torch.ones(3)
    terminated, mask = torch.tensor([False, True, False]), torch.tensor([True, True, False])
    # Only row 0 counts: row 1's next state ends the episode (no choice follows), row 2 is padding.
    assert L.interest_loss(probs, q_next, beta_next, terminated, mask).item() == pytest.approx(-1.0 / 2)
