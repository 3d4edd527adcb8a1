"""Polyak averaging of target networks (soc_rllib/algorithms/target_networks.py), checked by hand."""

from __future__ import annotations

import pytest
import torch

from soc_rllib.algorithms import target_networks

T = torch.tensor


def close(actual: torch.Tensor, expected, atol: float = 1e-6) -> bool:
    return torch.allclose(actual, torch.as_tensor(expected, dtype=actual.dtype), atol=atol)


@pytest.mark.parametrize("use_foreach", [True, False])
def test_polyak_update_tau_half(monkeypatch, use_foreach):
    if not use_foreach:
        monkeypatch.delattr(torch, "_foreach_lerp_", raising=False)
    target = [torch.nn.Parameter(T([0.0, 0.0])), torch.nn.Parameter(T([[4.0]]))]
    online = [torch.nn.Parameter(T([2.0, 4.0])), torch.nn.Parameter(T([[0.0]]))]
    target_networks.polyak_update(target, online, tau=0.5)
    # 0.5*online + 0.5*target
    assert close(target[0].data, [1.0, 2.0])
    assert close(target[1].data, [[2.0]])
    target_networks.polyak_update(target, online, tau=0.5)
    # 0.5*[2, 4] + 0.5*[1, 2] = [1.5, 3]; 0.5*0 + 0.5*2 = 1
    assert close(target[0].data, [1.5, 3.0])
    assert close(target[1].data, [[1.0]])
    # online untouched, no graph built
    assert close(online[0].data, [2.0, 4.0])
    assert target[0].grad_fn is None


def test_polyak_update_default_tau_is_small_step_towards_online():
    target = [torch.zeros(3)]
    target_networks.polyak_update(target, [torch.ones(3)])
    # 0.005*1 + 0.995*0
    assert close(target[0], [0.005, 0.005, 0.005])


def test_polyak_update_on_modules_and_integer_buffers():
    online = torch.nn.Linear(2, 1)
    target = torch.nn.Linear(2, 1)
    with torch.no_grad():
        online.weight.fill_(1.0)
        online.bias.fill_(1.0)
        target.weight.fill_(3.0)
        target.bias.fill_(3.0)
    target_networks.polyak_update(target.parameters(), online.parameters(), tau=0.25)
    # 0.25*1 + 0.75*3 = 2.5
    assert close(target.weight.data, [[2.5, 2.5]])
    assert close(target.bias.data, [2.5])
    int_target, int_online = [T([0])], [T([7])]
    target_networks.polyak_update(int_target, int_online, tau=0.25)
    assert int_target[0].item() == 7


def test_polyak_update_rejects_mismatch():
    with pytest.raises(ValueError, match="2 target tensors but 1"):
        target_networks.polyak_update([torch.zeros(1), torch.zeros(1)], [torch.zeros(1)])
    with pytest.raises(ValueError, match="tau"):
        target_networks.polyak_update([torch.zeros(1)], [torch.zeros(1)], tau=1.5)
