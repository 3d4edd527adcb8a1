"""Target networks: Polyak averaging of a target copy towards its online network.

RLlib has ``update_target_network``, which rebuilds both state dicts and loads a new one at every update (and
turns integer buffers into floats); this one lerps every floating tensor in place in one fused
``torch._foreach_lerp_`` and copies the rest, which matters at SOC's update rate.
"""

from __future__ import annotations

from collections.abc import Iterable

import torch
from torch import Tensor

from soc_rllib.algorithms.tensor_ops import check_same_shape


def polyak_update(target_params: Iterable[Tensor], online_params: Iterable[Tensor], tau: float = 0.005) -> None:
    """Polyak-average the target copies in place (thesis 3.2.5 and Algorithm 1).

    ``psibar_i <- tau psi_i + (1 - tau) psibar_i`` (and the same for phi_i).
    Algorithm 1 of the thesis prints ``psi_i <- tau psi_i (1 - tau) psi_i``: the
    ``+`` and the bar of the target are lost there; this is the intended update.

    Runs under ``torch.no_grad()`` and uses one batched ``torch._foreach_lerp_``
    where available (``lerp(target, online, tau) = target + tau (online - target)``).
    Non-floating tensors (e.g. integer buffers) are copied.

    Args:
        target_params: tensors of the target network, updated in place.
        online_params: the matching tensors of the online network, same order.
        tau: in ``[0, 1]``; 1 copies the online network, 0 leaves the target as is.
    """
    if not 0.0 <= tau <= 1.0:
        raise ValueError(f"`tau` must be in [0, 1], got {tau}.")
    targets = list(target_params)
    onlines = list(online_params)
    if len(targets) != len(onlines):
        raise ValueError(
            f"{len(targets)} target tensors but {len(onlines)} online tensors; pass the "
            "parameters of two networks of the same architecture, in the same order."
        )
    with torch.no_grad():
        float_targets, float_onlines = [], []
        for target, online in zip(targets, onlines):
            check_same_shape("target parameter", target, "online parameter", online)
            if target.is_floating_point():
                float_targets.append(target)
                float_onlines.append(online)
            else:
                target.copy_(online)
        if not float_targets:
            return
        if hasattr(torch, "_foreach_lerp_"):
            torch._foreach_lerp_(float_targets, float_onlines, tau)
        else:
            for target, online in zip(float_targets, float_onlines):
                target.lerp_(online, tau)
