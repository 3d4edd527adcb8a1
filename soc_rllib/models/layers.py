"""Grouped layers: one weight set per group (mechanism, critic, option), applied in one batched op.

The RIM cell, the critics and the encoders all run several small networks side by side; these layers
hold their weights stacked on a leading group axis so that the groups cost one ``baddbmm``, not a loop.
Plain PyTorch: nothing of RLlib.
"""

from __future__ import annotations

import math
from numbers import Integral

import torch
from torch import nn

__all__ = [
    "GroupLSTMCell",
    "GroupLinear",
    "IndexedGroupLinear",
    "LSTMState",
    "attention_layout",
    "check_positive",
    "select_set",
    "uniform_",
]

LSTMState = tuple[torch.Tensor, torch.Tensor]
"""``(h, c)``, each ``[B, K, H]``: hidden and cell state of every group."""


def uniform_(tensor: torch.Tensor, fan_in: int) -> None:
    """The default init of ``nn.Linear``/``nn.LSTM``: U(-1/sqrt(fan_in), 1/sqrt(fan_in))."""
    bound = 1.0 / math.sqrt(fan_in)
    nn.init.uniform_(tensor, -bound, bound)


def check_positive(name: str, value: int) -> int:
    """Validate a size argument; numpy integers (as Tune may sample them) are accepted."""
    if isinstance(value, bool) or not isinstance(value, Integral) or value < 1:
        raise ValueError(f"{name} must be a positive integer, got {value!r}")
    return int(value)


def select_set(y: torch.Tensor, num_sets: int, index: torch.Tensor) -> torch.Tensor:
    """Pick one weight set per sample from a group-major all-sets output.

    ``y`` is ``[G, B, S * out]`` (every set applied), ``index`` is ``[B]``; returns
    ``[G, B, out]``. One ``gather``: no loop over sets or samples.
    """
    groups, batch, width = y.shape
    out = width // num_sets
    y = y.view(groups, batch, num_sets, out)
    idx = index.view(1, batch, 1, 1).expand(groups, batch, 1, out)
    return torch.gather(y, 2, idx).squeeze(2)


class GroupLinear(nn.Module):
    """A separate linear map per group, applied to all groups in one batched op.

    The mechanisms of a RIM must not share weights (they are *independent*), yet a
    Python loop over them would dominate the cost of the small layers. Input
    ``[*, G, in]`` -> output ``[*, G, out]``.
    """

    def __init__(self, num_groups: int, in_features: int, out_features: int, bias: bool = True) -> None:
        super().__init__()
        check_positive("num_groups", num_groups)
        check_positive("in_features", in_features)
        check_positive("out_features", out_features)
        self.num_groups = num_groups
        self.in_features = in_features
        self.out_features = out_features
        self.weight = nn.Parameter(torch.empty(num_groups, in_features, out_features))
        self.bias = nn.Parameter(torch.empty(num_groups, out_features)) if bias else None
        self.reset_parameters()

    def reset_parameters(self) -> None:
        uniform_(self.weight, self.in_features)
        if self.bias is not None:
            uniform_(self.bias, self.in_features)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        lead = x.shape[:-2]
        x_gm = x.reshape(-1, self.num_groups, self.in_features).transpose(0, 1)
        y = self.forward_group_major(x_gm)
        return y.transpose(0, 1).reshape(*lead, self.num_groups, self.out_features)

    def forward_group_major(self, x: torch.Tensor) -> torch.Tensor:
        """``[G, B, in]`` -> ``[G, B, out]``: the copy-free layout of the RIM loop."""
        if self.bias is None:
            return torch.bmm(x, self.weight)
        return torch.baddbmm(self.bias.unsqueeze(1), x, self.weight)

    def forward_shared(self, x: torch.Tensor) -> torch.Tensor:
        """Apply every group's map to the same input: ``[*, in]`` -> ``[*, G, out]``.

        Used for per-option maps of one input (SepV): all options in one matmul.
        """
        lead = x.shape[:-1]
        w = self.weight.permute(1, 0, 2).reshape(self.in_features, -1)
        flat = x.reshape(-1, self.in_features)
        y = flat @ w if self.bias is None else torch.addmm(self.bias.reshape(-1), flat, w)
        return y.view(*lead, self.num_groups, self.out_features)

    def extra_repr(self) -> str:
        return (
            f"num_groups={self.num_groups}, in_features={self.in_features}, "
            f"out_features={self.out_features}, bias={self.bias is not None}"
        )


class IndexedGroupLinear(nn.Module):
    """``num_sets`` stacked ``GroupLinear`` weight sets, one chosen per sample.

    SepComm gives each option its own communication weights; a batch mixes options,
    so each sample picks its set by index. All sets are applied in one ``bmm`` and
    the chosen one gathered, which for a handful of options is cheaper than
    materialising per-sample weight matrices. Input ``[B, G, in]`` and index ``[B]``
    (long, in ``[0, num_sets)``) -> ``[B, G, out]``.
    """

    def __init__(self, num_sets: int, num_groups: int, in_features: int, out_features: int, bias: bool = True) -> None:
        super().__init__()
        check_positive("num_sets", num_sets)
        check_positive("num_groups", num_groups)
        check_positive("in_features", in_features)
        check_positive("out_features", out_features)
        self.num_sets = num_sets
        self.num_groups = num_groups
        self.in_features = in_features
        self.out_features = out_features
        self.weight = nn.Parameter(torch.empty(num_sets, num_groups, in_features, out_features))
        self.bias = nn.Parameter(torch.empty(num_sets, num_groups, out_features)) if bias else None
        self.reset_parameters()

    def reset_parameters(self) -> None:
        uniform_(self.weight, self.in_features)
        if self.bias is not None:
            uniform_(self.bias, self.in_features)

    def stacked(self) -> tuple[torch.Tensor, torch.Tensor | None]:
        """All sets side by side: weight ``[G, in, S*out]``, bias ``[G, 1, S*out]``.

        Computed once per call of the RIM cell, outside its time loop.
        """
        w = self.weight.permute(1, 2, 0, 3).reshape(self.num_groups, self.in_features, -1)
        b = None if self.bias is None else self.bias.permute(1, 0, 2).reshape(self.num_groups, 1, -1)
        return w, b

    def forward(self, x: torch.Tensor, index: torch.Tensor) -> torch.Tensor:
        w, b = self.stacked()
        x_gm = x.transpose(0, 1)
        y = torch.bmm(x_gm, w) if b is None else torch.baddbmm(b, x_gm, w)
        return select_set(y, self.num_sets, index.long()).transpose(0, 1)

    def extra_repr(self) -> str:
        return (
            f"num_sets={self.num_sets}, num_groups={self.num_groups}, in_features={self.in_features}, "
            f"out_features={self.out_features}, bias={self.bias is not None}"
        )


class GroupLSTMCell(nn.Module):
    """One independent LSTM cell per mechanism, all computed in one batched op.

    Gate order is ``i, f, o, g`` (input, forget, output, cell candidate; note that
    ``torch.nn.LSTMCell`` uses ``i, f, g, o``): the three sigmoid gates are contiguous,
    so one sigmoid covers them. Mechanism ``k`` has its
    own ``weight_ih[k]`` ``[in, 4H]``, ``weight_hh[k]`` ``[H, 4H]`` and ``bias[k]``.
    ``h`` and ``c`` stay distinct and the initial state is zeros (the nearest public
    code overwrote ``c`` with ``h`` and drew random initial states).
    Input ``[B, K, in]``, state ``(h, c)`` each ``[B, K, H]``.

    ``fused=True`` runs :meth:`unroll` over more than one step as one ``torch.lstm`` call (oneDNN's fused
    LSTM on CPU) with the groups as one block-diagonal LSTM, instead of a loop of small ops per step: the same
    function, computed in another order, so equal to float rounding, not bit for bit. A single step (acting)
    keeps the loop, which is cheaper there (``benchmarks/results/soc_speed.md``).
    """

    # Rows of torch's gate order (i, f, g, o) in this cell's (i, f, o, g).
    TORCH_GATE_ORDER = (0, 1, 3, 2)

    def __init__(self, num_mechanisms: int, input_size: int, hidden_size: int, fused: bool = False) -> None:
        super().__init__()
        check_positive("num_mechanisms", num_mechanisms)
        check_positive("input_size", input_size)
        check_positive("hidden_size", hidden_size)
        self.num_mechanisms = num_mechanisms
        self.input_size = input_size
        self.hidden_size = hidden_size
        self.fused = bool(fused)
        self.weight_ih = nn.Parameter(torch.empty(num_mechanisms, input_size, 4 * hidden_size))
        self.weight_hh = nn.Parameter(torch.empty(num_mechanisms, hidden_size, 4 * hidden_size))
        self.bias = nn.Parameter(torch.empty(num_mechanisms, 4 * hidden_size))
        self.reset_parameters()

    def reset_parameters(self) -> None:
        for p in (self.weight_ih, self.weight_hh, self.bias):
            uniform_(p, self.hidden_size)

    def initial_state(self, batch_size: int) -> LSTMState:
        """Zeros ``(h, c)``, each ``[batch_size, K, H]``, on the cell's device and dtype."""
        shape = (batch_size, self.num_mechanisms, self.hidden_size)
        h = self.bias.new_zeros(shape)
        return h, h.clone()

    def input_gates(self, x: torch.Tensor) -> torch.Tensor:
        """Input half of the gates, bias included: ``[K, N, in]`` -> ``[K, N, 4H]``.

        Mechanism-major. It does not depend on the recurrent state, so a sequence
        computes it for all steps at once.
        """
        return torch.baddbmm(self.bias.unsqueeze(1), x, self.weight_ih)

    def step(self, input_gates: torch.Tensor, h: torch.Tensor, c: torch.Tensor) -> LSTMState:
        """One LSTM step from precomputed input gates, mechanism-major ``[K, B, *]``."""
        gates = torch.baddbmm(input_gates, h, self.weight_hh)
        hs = self.hidden_size
        # split (not slicing): its backward is one cat, slicing's is zeros + copy per slice.
        ifo, g = gates.split([3 * hs, hs], dim=-1)
        i, f, o = torch.sigmoid(ifo).split(hs, dim=-1)
        c_new = torch.addcmul(f * c, i, torch.tanh(g))
        h_new = o * torch.tanh(c_new)
        return h_new, c_new

    def unroll(self, x: torch.Tensor, state: LSTMState) -> tuple[torch.Tensor, LSTMState]:
        """Run over time from ``state`` (``(h, c)``, each ``[N, K, H]``) on mechanism-major ``x [K, N, T, in]``.

        Returns the hidden state of every step, mechanism-major ``[K, N, T, H]``, and
        the final ``(h, c)``, each ``[N, K, H]``. The input gates of all steps are one
        op; only the recurrence loops over T.
        """
        if self.fused and x.shape[2] > 1:  # one step (acting): torch.lstm's set-up costs more than the loop's ops
            return self._fused_unroll(x, state)
        k, n, steps, _ = x.shape
        gates = self.input_gates(x.reshape(k, n * steps, -1)).view(k, n, steps, -1)
        h, c = state[0].transpose(0, 1), state[1].transpose(0, 1)
        hidden = []
        # unbind, not indexing: its backward is one stack instead of a zero-filled copy per step.
        for gates_t in gates.unbind(dim=2):
            h, c = self.step(gates_t, h, c)
            hidden.append(h)
        return torch.stack(hidden, dim=2), (h.transpose(0, 1), c.transpose(0, 1))

    def _fused_unroll(self, x: torch.Tensor, state: LSTMState) -> tuple[torch.Tensor, LSTMState]:
        """:meth:`unroll` by ``torch.lstm``: group k's units are units ``k*H .. (k+1)*H - 1`` of one LSTM."""
        k, n, steps, inputs = x.shape
        hs = self.hidden_size
        order = list(self.TORCH_GATE_ORDER)
        w_ih = self.weight_ih.view(k, inputs, 4, hs)[:, :, order]  # [K, in, gate, H]
        w_hh = self.weight_hh.view(k, hs, 4, hs)[:, :, order]
        bias = self.bias.view(k, 4, hs)[:, order].transpose(0, 1).reshape(-1)  # [gate, K, H] flattened
        if k == 1:
            w_ih_rows = w_ih[0].permute(1, 2, 0).reshape(4 * hs, inputs)
            w_hh_rows = w_hh[0].permute(1, 2, 0).reshape(4 * hs, hs)
        else:  # block-diagonal: row (gate, k, unit) reads only group k's inputs and hidden state
            eye = torch.eye(k, dtype=x.dtype, device=x.device)
            w_ih_rows = torch.einsum("kmgj,kl->gkjlm", w_ih, eye).reshape(4 * k * hs, k * inputs)
            w_hh_rows = torch.einsum("kmgj,kl->gkjlm", w_hh, eye).reshape(4 * k * hs, k * hs)
        params = [w_ih_rows, w_hh_rows, bias, torch.zeros_like(bias)]
        flat_x = x.permute(1, 2, 0, 3).reshape(n, steps, k * inputs)
        h0, c0 = state[0].reshape(1, n, k * hs), state[1].reshape(1, n, k * hs)
        out, h, c = torch.lstm(flat_x, (h0, c0), params, True, 1, 0.0, self.training, False, True)
        hidden = out.view(n, steps, k, hs).permute(2, 0, 1, 3)
        return hidden, (h.view(n, k, hs), c.view(n, k, hs))

    def extra_repr(self) -> str:
        fused = ", fused=True" if self.fused else ""
        return (
            f"num_mechanisms={self.num_mechanisms}, input_size={self.input_size}, hidden_size={self.hidden_size}"
            + fused
        )


def attention_layout(qkv: torch.Tensor, heads: tuple[int, int, int]) -> tuple[torch.Tensor, ...]:
    """Queries ``[B*nh, dk, K]``, keys ``[B*nh, K, dk]``, values ``[B*nh, dv, K]`` of ``qkv [K, B, W]``."""
    num_heads, dk, dv = heads
    k, batch, _ = qkv.shape
    q, key, val = qkv.split([num_heads * dk, num_heads * dk, num_heads * dv], dim=-1)
    return (
        q.reshape(k, batch * num_heads, dk).permute(1, 2, 0),
        key.reshape(k, batch * num_heads, dk).transpose(0, 1),
        val.reshape(k, batch * num_heads, dv).permute(1, 2, 0),
    )
