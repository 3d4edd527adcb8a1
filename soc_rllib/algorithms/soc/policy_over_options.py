"""The policy over options pi_Omega and call-and-return option execution, as pure functions of tensors.

The RLModule acts with them (pick an option, sample its termination, keep or switch it); the Learner takes
pi_Omega's probabilities for the option value V under pi_Omega (``losses.state_values``, eq. 3.15).
Batched over a leading ``[*B]``, per-option tensors with a trailing ``[n_options]`` axis, as in ``losses``.
"""

from __future__ import annotations

import torch
from torch import Tensor

from soc_rllib.algorithms.tensor_ops import check_same_shape


def epsilon_greedy_option_probs(q_psi: Tensor, epsilon: float) -> Tensor:
    """Probabilities of the epsilon-greedy policy over options on ``q_psi``.

    ``pi_Omega(omega | s) = (1 - epsilon) [omega = argmax Q_psi(s, .)] + epsilon / |Omega|``.
    Feed it to ``losses.state_values`` for the expected value under pi_Omega.

    Args:
        q_psi: shape ``[*B, n_options]`` (typically ``min(Q_psi1, Q_psi2)``).
        epsilon: exploration probability in ``[0, 1]``.

    Returns:
        Shape ``[*B, n_options]``, rows summing to 1.
    """
    if not 0.0 <= epsilon <= 1.0:
        raise ValueError(f"`epsilon` must be in [0, 1], got {epsilon}.")
    n_options = q_psi.shape[-1]
    greedy = torch.nn.functional.one_hot(q_psi.argmax(dim=-1), n_options).to(q_psi.dtype)
    return (1.0 - epsilon) * greedy + epsilon / n_options


def boltzmann_option_probs(q_psi: Tensor, temperature: float) -> Tensor:
    """Probabilities of the Boltzmann (softmax) policy over options.

    ``pi_Omega(omega | s) = exp(Q_psi(s, omega) / T) / sum_omega' exp(Q_psi(s, omega') / T)``.

    Args:
        q_psi: shape ``[*B, n_options]``.
        temperature: ``T > 0``; small T approaches greedy, large T uniform.

    Returns:
        Shape ``[*B, n_options]``, rows summing to 1.
    """
    if temperature <= 0.0:
        raise ValueError(f"`temperature` must be > 0, got {temperature}.")
    return torch.softmax(q_psi / temperature, dim=-1)


def policy_over_options_probs(
    q_psi: Tensor, selection: str, epsilon: float, temperature: float, interest: Tensor | None = None
) -> Tensor:
    """pi_Omega(. | s) of the configured policy over options, so acting, V_psi and the interest loss use one
    distribution.

    Args:
        q_psi: shape ``[*B, n_options]``.
        selection: ``"epsilon_greedy"`` (:func:`epsilon_greedy_option_probs`) or
            ``"boltzmann"`` (:func:`boltzmann_option_probs`).
        epsilon: used by epsilon-greedy only.
        temperature: used by Boltzmann only.
        interest: I(s, .) ``[*B, n_options]`` where interest functions are learned: the result is then
            pi_{I,Omega} (:func:`interest_weighted_probs`), with the gradient to ``interest`` kept.

    Returns:
        Shape ``[*B, n_options]``, rows summing to 1.
    """
    if selection == "epsilon_greedy":
        probs = epsilon_greedy_option_probs(q_psi, epsilon)
    elif selection == "boltzmann":
        probs = boltzmann_option_probs(q_psi, temperature)
    else:
        raise ValueError(f"`selection` must be 'epsilon_greedy' or 'boltzmann', got {selection!r}.")
    return probs if interest is None else interest_weighted_probs(probs, interest)


def interest_weighted_probs(option_probs: Tensor, interest: Tensor) -> Tensor:
    """pi_{I,Omega}: pi_Omega reweighted by each option's interest in the state (Khetarpal et al. 2020, eq. 3).

    ``pi_I(omega | s) = I_omega(s) pi_Omega(omega | s) / sum_omega' I_omega'(s) pi_Omega(omega' | s)``: an option
    of no interest in a state is not picked there; equal interests leave pi_Omega as it is.

    Args:
        option_probs: pi_Omega(. | s), ``[*B, n_options]``, rows summing to 1.
        interest: I(s, .) in (0, 1], ``[*B, n_options]``.

    Returns:
        Shape ``[*B, n_options]``, rows summing to 1.
    """
    check_same_shape("interest", interest, "option_probs", option_probs)
    weighted = interest * option_probs
    return weighted / weighted.sum(dim=-1, keepdim=True)


# --------------------------------------------------------------------------- #
# Option execution (call-and-return, thesis 3.2 and Algorithm 1)
# --------------------------------------------------------------------------- #


def sample_options(option_probs: Tensor) -> Tensor:
    """Draw one option per state from pi_Omega, e.g. :func:`policy_over_options_probs`.

    Args:
        option_probs: shape ``[*B, n_options]``, rows summing to 1.

    Returns:
        Option indices, ``torch.long``, shape ``[*B]``.
    """
    flat_options = torch.multinomial(option_probs.reshape(-1, option_probs.shape[-1]), num_samples=1)
    return flat_options.reshape(option_probs.shape[:-1])


def sample_termination(beta: Tensor) -> Tensor:
    """Sample the termination event ``b ~ Bernoulli(beta_omega(s))``.

    Args:
        beta: termination probabilities in ``[0, 1]``, shape ``[*B]``.

    Returns:
        Boolean, shape ``[*B]``; ``True`` where the option terminates.
    """
    return torch.rand(beta.shape, device=beta.device) < beta


def call_and_return_option(
    prev_option: Tensor, beta_fired: Tensor, new_option: Tensor, episode_start: Tensor
) -> Tensor:
    """Call-and-return option execution: the option that acts now.

    Keep the previous option unless its termination fired in the current state
    or a new episode starts; then take the option newly chosen by pi_Omega.

    Args:
        prev_option: omega_{t-1}, long ``[*B]`` (any value where an episode starts).
        beta_fired: bool ``[*B]``, whether omega_{t-1} terminated at s_t.
        new_option: the option pi_Omega chose at s_t, long ``[*B]``.
        episode_start: bool ``[*B]``, True at the first step of an episode.

    Returns:
        omega_t, shape ``[*B]``.
    """
    check_same_shape("beta_fired", beta_fired, "prev_option", prev_option)
    check_same_shape("new_option", new_option, "prev_option", prev_option)
    check_same_shape("episode_start", episode_start, "prev_option", prev_option)
    switch = beta_fired.to(torch.bool) | episode_start.to(torch.bool)
    return torch.where(switch, new_option, prev_option)
