"""Unit tests of the policy over options and call-and-return execution (soc/policy_over_options.py).

Expected probabilities are worked out by hand; sampled options are checked against them within a few
standard errors.
"""

from __future__ import annotations

import math

import pytest
import torch

from soc_rllib.algorithms.soc import losses as L
from soc_rllib.algorithms.soc import policy_over_options as P

T = torch.tensor


def close(actual: torch.Tensor, expected, atol: float = 1e-6) -> bool:
    return torch.allclose(actual, torch.as_tensor(expected, dtype=actual.dtype), atol=atol)


def test_epsilon_greedy_option_probs():
    q = T([[1.0, 3.0, 2.0]])
    # greedy option 1 gets 1 - 0.3 + 0.3/3 = 0.8, others 0.3/3 = 0.1
    assert close(P.epsilon_greedy_option_probs(q, 0.3), [[0.1, 0.8, 0.1]])
    # expectation: 0.1*1 + 0.8*3 + 0.1*2 = 2.7
    assert close(L.state_values(q, P.epsilon_greedy_option_probs(q, 0.3)), [2.7])


def test_boltzmann_option_probs():
    q = T([[0.0, math.log(3.0)]])
    # T=1: exp(0)=1, exp(ln 3)=3 -> [1/4, 3/4]
    assert close(P.boltzmann_option_probs(q, 1.0), [[0.25, 0.75]])
    # T=0.5: exp(0)=1, exp(2 ln 3)=9 -> [1/10, 9/10]
    assert close(P.boltzmann_option_probs(q, 0.5), [[0.1, 0.9]])
    with pytest.raises(ValueError, match="temperature"):
        P.boltzmann_option_probs(q, 0.0)


def test_policy_over_options_probs_picks_the_configured_distribution():
    q = T([[0.0, math.log(3.0)]])
    # epsilon-greedy, epsilon 0.2: greedy option 1 gets 0.8 + 0.2/2 = 0.9; the temperature is ignored
    assert close(P.policy_over_options_probs(q, "epsilon_greedy", 0.2, 1.0), [[0.1, 0.9]])
    # Boltzmann, T=1: [1/4, 3/4]; epsilon is ignored
    assert close(P.policy_over_options_probs(q, "boltzmann", 0.2, 1.0), [[0.25, 0.75]])
    with pytest.raises(ValueError, match="selection"):
        P.policy_over_options_probs(q, "greedy", 0.2, 1.0)


N_SAMPLES = 3000


def _q_greedy_option_1(n: int = N_SAMPLES) -> torch.Tensor:
    return T([0.0, 1.0, 0.5]).expand(n, 3)


def test_sampled_options_of_one_hot_probs_are_the_hot_option():
    probs = T([[[0.0, 1.0, 0.0], [1.0, 0.0, 0.0]], [[0.0, 0.0, 1.0], [1.0, 0.0, 0.0]]])
    options = P.sample_options(probs)
    assert options.shape == (2, 2)
    assert options.dtype == torch.long
    assert options.tolist() == [[1, 0], [2, 0]]


def test_sampled_epsilon_greedy_options_follow_their_probabilities():
    q = _q_greedy_option_1()
    torch.manual_seed(0)
    uniform = torch.bincount(P.sample_options(P.epsilon_greedy_option_probs(q, 1.0)), minlength=3) / N_SAMPLES
    # each option ~ 1/3 (std ~ 0.009 with 3000 samples)
    assert torch.all((uniform > 0.29) & (uniform < 0.38)), uniform
    options = P.sample_options(P.epsilon_greedy_option_probs(q, 0.3))
    # greedy option 1: 0.7 + 0.3/3 = 0.8 (std ~ 0.007)
    assert 0.76 < (options == 1).float().mean() < 0.84
    assert P.sample_options(P.epsilon_greedy_option_probs(q, 0.0)).eq(1).all()


def test_sampled_boltzmann_options_follow_their_probabilities():
    q = T([0.0, math.log(3.0)]).expand(N_SAMPLES, 2)
    torch.manual_seed(0)
    options = P.sample_options(P.boltzmann_option_probs(q, 1.0))
    # P(option 1) = 3/4 (std ~ 0.008)
    assert 0.71 < (options == 1).float().mean() < 0.79


def test_sample_termination_extremes():
    torch.manual_seed(0)
    assert not P.sample_termination(torch.zeros(100)).any()
    assert P.sample_termination(torch.ones(100)).all()
    half = P.sample_termination(torch.full((N_SAMPLES,), 0.5)).float().mean()
    assert 0.45 < half < 0.55


def test_call_and_return_keeps_switches_and_restarts():
    prev = T([0, 1, 2, 0])
    beta_fired = T([False, True, False, True])
    new = T([2, 2, 1, 1])
    start = T([False, False, True, True])
    # 0: beta did not fire -> keep 0; 1: fired -> new 2; 2: episode start -> new 1; 3: both -> new 1
    assert P.call_and_return_option(prev, beta_fired, new, start).tolist() == [0, 2, 1, 1]


def test_call_and_return_batched_over_time():
    prev = T([[0, 0], [1, 1]])
    fired = T([[False, True], [False, False]])
    new = T([[3, 3], [2, 2]])
    start = T([[False, False], [True, False]])
    assert P.call_and_return_option(prev, fired, new, start).tolist() == [[0, 3], [2, 1]]


def test_interest_reweights_pi_omega_and_an_option_of_no_interest_is_never_chosen():
    probs = T([[0.1, 0.8, 0.1], [0.5, 0.25, 0.25]])
    interest = T([[1.0, 0.5, 0.0], [0.3, 0.3, 0.3]])
    # row 0: weights 0.1, 0.4, 0 over a sum 0.5; row 1: equal interests leave pi_Omega as it is.
    assert close(P.interest_weighted_probs(probs, interest), [[0.2, 0.8, 0.0], probs[1].tolist()])
    torch.manual_seed(0)
    drawn = P.sample_options(P.interest_weighted_probs(probs[:1].expand(2000, 3), interest[:1].expand(2000, 3)))
    assert (drawn != 2).all() and (drawn == 0).float().mean() == pytest.approx(0.2, abs=0.03)
    with pytest.raises(ValueError, match="interest"):
        P.interest_weighted_probs(probs, interest[:, :2])


def test_the_configured_policy_over_options_takes_the_interest_and_passes_its_gradient():
    q = T([[0.0, 2.0, 1.0]])
    interest = T([[1.0, 0.5, 0.25]]).requires_grad_()
    weighted = P.policy_over_options_probs(q, "epsilon_greedy", 0.3, 1.0, interest)
    # pi_Omega (0.1, 0.8, 0.1) weighted by the interest: 0.1, 0.4, 0.025 over a sum 0.525.
    assert close(weighted, [[0.1 / 0.525, 0.4 / 0.525, 0.025 / 0.525]])
    weighted[0, 0].backward()
    assert interest.grad is not None and interest.grad.abs().sum() > 0
    assert close(P.policy_over_options_probs(q, "epsilon_greedy", 0.3, 1.0), [[0.1, 0.8, 0.1]])
