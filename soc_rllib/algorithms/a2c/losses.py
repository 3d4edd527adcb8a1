"""A2C's advantages and loss as pure functions of tensors.

Synchronous advantage actor-critic (Mnih et al. 2016, the thesis's A2C and
A2C-RIM baselines): the actor follows the policy gradient weighted by an
advantage estimate, the critic regresses V(s) on the matching return, and an
entropy bonus keeps the policy exploring. The Learner only gathers the
tensors from the batch and the module and wires them to these functions.

Conventions:

* Rollout tensors are ``[B, T]``: one row per episode chunk, valid steps first,
  then padding. ``mask`` (bool ``[B, T]``) marks the valid steps.
* ``values`` has one column more than the rollout, ``[B, T + 1]``: column ``t``
  is V(s_t) and, for a row of ``L`` valid steps, column ``L`` is the value of the
  observation after the row's last step, the bootstrap value.
* ``terminated`` is the environment's termination flag of each step. A
  time-limit truncation, or the end of a rollout in mid-episode, is not a
  termination: the return bootstraps there from V(s_T).

Only ``torch`` is imported here: nothing of RLlib.
"""

from __future__ import annotations

from typing import NamedTuple

import torch
from torch import Tensor

from soc_rllib.algorithms.tensor_ops import masked_mean

__all__ = ["A2CLoss", "a2c_loss", "advantages"]


class A2CLoss(NamedTuple):
    """The total loss and its three terms (each a scalar tensor)."""

    total: Tensor
    policy: Tensor
    value: Tensor
    entropy: Tensor


def advantages(
    rewards: Tensor,
    values: Tensor,
    terminated: Tensor,
    mask: Tensor,
    gamma: float,
    lambda_: float,
) -> tuple[Tensor, Tensor]:
    """GAE(lambda) advantages and value targets of each row (Schulman et al. 2016).

    ``delta_t = r_t + gamma (1 - terminated_t) V(s_{t+1}) - V(s_t)``
    ``A_t = delta_t + gamma lambda (1 - terminated_t) A_{t+1}``, with ``A = 0`` after a row's last step
    ``target_t = A_t + V(s_t)``

    ``lambda_ = 1`` gives A2C's n-step advantage: the discounted rewards to the
    end of the row plus the discounted bootstrap value V(s_T), unless the
    episode terminated within the row. ``lambda_ = 0`` gives the one-step TD error.

    Args:
        rewards: r_t, ``[B, T]``.
        values: V(s_0 .. s_T) of each row, ``[B, T + 1]`` (see the module docstring).
        terminated: bool, ``[B, T]``: True where the episode terminated after step t.
        mask: bool, ``[B, T]``: the valid steps, a prefix of each row.
        gamma: discount.
        lambda_: GAE's lambda in ``[0, 1]``.

    Returns:
        ``(advantages, value_targets)``, each ``[B, T]``, detached; 0 on padding.
    """
    if values.shape != (*rewards.shape[:-1], rewards.shape[-1] + 1):
        raise ValueError(
            f"`values` must have one column more than `rewards` (the bootstrap value): "
            f"got {tuple(values.shape)} for rewards {tuple(rewards.shape)}"
        )
    with torch.no_grad():
        not_terminated = 1.0 - terminated.to(values.dtype)
        deltas = rewards + gamma * not_terminated * values[:, 1:] - values[:, :-1]
        deltas = torch.where(mask, deltas, torch.zeros_like(deltas))
        carry = gamma * lambda_ * not_terminated
        # The recurrence over time; each step is one op over the whole batch. Padding
        # has zero deltas, so a row's last valid step carries nothing from beyond it.
        running = torch.zeros_like(deltas[:, 0])
        reversed_advantages = []
        for delta_t, carry_t in zip(deltas.unbind(1)[::-1], carry.unbind(1)[::-1]):
            running = delta_t + carry_t * running
            reversed_advantages.append(running)
        adv = torch.stack(reversed_advantages[::-1], dim=1)
        targets = torch.where(mask, adv + values[:, :-1], torch.zeros_like(adv))
    return adv, targets


def a2c_loss(
    log_probs: Tensor,
    entropy: Tensor,
    values: Tensor,
    advantages: Tensor,
    value_targets: Tensor,
    mask: Tensor,
    vf_loss_coeff: float,
    entropy_coeff: float,
) -> A2CLoss:
    """The A2C objective, averaged over the valid steps.

    ``policy = -mean(log pi(a_t | s_t) A_t)``   (advantage detached)
    ``value = mean(1/2 (V(s_t) - target_t)^2)``   (target detached)
    ``entropy = mean(H(pi(. | s_t)))``
    ``total = policy + vf_loss_coeff * value - entropy_coeff * entropy``

    Args:
        log_probs: log pi(a_t | s_t) of the actions taken, ``[B, T]``.
        entropy: H(pi(. | s_t)), ``[B, T]``.
        values: V(s_t) with gradient, ``[B, T]``.
        advantages, value_targets: from :func:`advantages`, ``[B, T]``.
        mask: bool valid steps, ``[B, T]``; padded steps add nothing.
        vf_loss_coeff: weight of the value loss.
        entropy_coeff: weight of the entropy bonus.
    """
    policy = -masked_mean(log_probs * advantages.detach(), mask)
    value = masked_mean(0.5 * (values - value_targets.detach()) ** 2, mask)
    mean_entropy = masked_mean(entropy, mask)
    total = policy + vf_loss_coeff * value - entropy_coeff * mean_entropy
    return A2CLoss(total, policy, value, mean_entropy)
