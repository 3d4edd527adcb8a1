"""Recurrent Independent Mechanisms (RIM) cell with the two selectors of the project.

The cell is the recurrent core of SOC's intra-option policy (thesis section 3.3.2)
and of the A2C-RIM baseline (Goyal et al. 2019, "Recurrent Independent Mechanisms"):

* ``selector="option"`` (SOC, eq. 3.21): a trainable look-up table ``W^P`` maps the
  current option to scores ``softmax(W^P[omega])`` over the K mechanisms; the top-k
  mechanisms are active and each active one reads ``score_k * W^V x``. The selection
  depends on the option only, never on the recurrent state: an option keeps a fixed
  context (a fixed subset of the factored state) over time, by design.
* ``selector="standard"`` (A2C-RIM): each mechanism queries ``[null input, x]`` from
  its previous hidden state; the top-k mechanisms that attend most to the real input
  are active and read their attention-weighted value.

Both then run one LSTM per mechanism (``GroupLSTMCell``, one batched op) and the
sparse communication of eq. 3.22: active mechanisms read every mechanism's state
through multi-head attention with a residual. Inactive mechanisms keep ``h`` and
``c`` bit-exactly and get no gradient from the step (``torch.where`` blocks the
path through their new values).

Ablations of thesis Fig. 5-9: ``joint_p`` (one ``W^P`` row shared by all options),
``sep_v`` (a ``W^V`` per option), ``sep_comm`` (communication weights per option).

This module is plain PyTorch; it knows nothing of RLlib.

Layout: the public API uses batch-major tensors ``[B, K, ...]``. The recurrent loop
runs mechanism-major (``[K, B, ...]``) internally so that every per-mechanism
matrix product is a single ``bmm``/``baddbmm`` on contiguous operands; everything that does
not depend on the recurrent state (the option attention, the input half of the LSTM
gates, the keys and values of the standard selector) is computed for all time steps
at once before the loop.
"""

from __future__ import annotations

import math
from numbers import Integral

import torch
from torch import nn

__all__ = [
    "SELECTORS",
    "GroupLSTMCell",
    "GroupLinear",
    "IndexedGroupLinear",
    "RIMCell",
    "RIMState",
]

RIMState = tuple[torch.Tensor, torch.Tensor]
"""``(h, c)``, each ``[B, K, H]``: hidden and cell state of every mechanism."""

SELECTORS = ("option", "standard")


def _uniform_(tensor: torch.Tensor, fan_in: int) -> None:
    """The default init of ``nn.Linear``/``nn.LSTM``: U(-1/sqrt(fan_in), 1/sqrt(fan_in))."""
    bound = 1.0 / math.sqrt(fan_in)
    nn.init.uniform_(tensor, -bound, bound)


def _check_positive(name: str, value: int) -> int:
    """Validate a size argument; numpy integers (as Tune may sample them) are accepted."""
    if isinstance(value, bool) or not isinstance(value, Integral) or value < 1:
        raise ValueError(f"{name} must be a positive integer, got {value!r}")
    return int(value)


def _select_set(y: torch.Tensor, num_sets: int, index: torch.Tensor) -> torch.Tensor:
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
        _check_positive("num_groups", num_groups)
        _check_positive("in_features", in_features)
        _check_positive("out_features", out_features)
        self.num_groups = num_groups
        self.in_features = in_features
        self.out_features = out_features
        self.weight = nn.Parameter(torch.empty(num_groups, in_features, out_features))
        self.bias = nn.Parameter(torch.empty(num_groups, out_features)) if bias else None
        self.reset_parameters()

    def reset_parameters(self) -> None:
        _uniform_(self.weight, self.in_features)
        if self.bias is not None:
            _uniform_(self.bias, self.in_features)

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
        _check_positive("num_sets", num_sets)
        _check_positive("num_groups", num_groups)
        _check_positive("in_features", in_features)
        _check_positive("out_features", out_features)
        self.num_sets = num_sets
        self.num_groups = num_groups
        self.in_features = in_features
        self.out_features = out_features
        self.weight = nn.Parameter(torch.empty(num_sets, num_groups, in_features, out_features))
        self.bias = nn.Parameter(torch.empty(num_sets, num_groups, out_features)) if bias else None
        self.reset_parameters()

    def reset_parameters(self) -> None:
        _uniform_(self.weight, self.in_features)
        if self.bias is not None:
            _uniform_(self.bias, self.in_features)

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
        return _select_set(y, self.num_sets, index.long()).transpose(0, 1)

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
    """

    def __init__(self, num_mechanisms: int, input_size: int, hidden_size: int) -> None:
        super().__init__()
        _check_positive("num_mechanisms", num_mechanisms)
        _check_positive("input_size", input_size)
        _check_positive("hidden_size", hidden_size)
        self.num_mechanisms = num_mechanisms
        self.input_size = input_size
        self.hidden_size = hidden_size
        self.weight_ih = nn.Parameter(torch.empty(num_mechanisms, input_size, 4 * hidden_size))
        self.weight_hh = nn.Parameter(torch.empty(num_mechanisms, hidden_size, 4 * hidden_size))
        self.bias = nn.Parameter(torch.empty(num_mechanisms, 4 * hidden_size))
        self.reset_parameters()

    def reset_parameters(self) -> None:
        for p in (self.weight_ih, self.weight_hh, self.bias):
            _uniform_(p, self.hidden_size)

    def initial_state(self, batch_size: int) -> RIMState:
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

    def step(self, input_gates: torch.Tensor, h: torch.Tensor, c: torch.Tensor) -> RIMState:
        """One LSTM step from precomputed input gates, mechanism-major ``[K, B, *]``."""
        gates = torch.baddbmm(input_gates, h, self.weight_hh)
        hs = self.hidden_size
        # split (not slicing): its backward is one cat, slicing's is zeros + copy per slice.
        ifo, g = gates.split([3 * hs, hs], dim=-1)
        i, f, o = torch.sigmoid(ifo).split(hs, dim=-1)
        c_new = torch.addcmul(f * c, i, torch.tanh(g))
        h_new = o * torch.tanh(c_new)
        return h_new, c_new

    def unroll(self, x: torch.Tensor, state: RIMState) -> tuple[torch.Tensor, RIMState]:
        """Run over time from ``state`` (``(h, c)``, each ``[N, K, H]``) on mechanism-major ``x [K, N, T, in]``.

        Returns the hidden state of every step, mechanism-major ``[K, N, T, H]``, and
        the final ``(h, c)``, each ``[N, K, H]``. The input gates of all steps are one
        op; only the recurrence loops over T.
        """
        k, n, steps, _ = x.shape
        gates = self.input_gates(x.reshape(k, n * steps, -1)).view(k, n, steps, -1)
        h, c = state[0].transpose(0, 1), state[1].transpose(0, 1)
        hidden = []
        # unbind, not indexing: its backward is one stack instead of a zero-filled copy per step.
        for gates_t in gates.unbind(dim=2):
            h, c = self.step(gates_t, h, c)
            hidden.append(h)
        return torch.stack(hidden, dim=2), (h.transpose(0, 1), c.transpose(0, 1))

    def forward(self, x: torch.Tensor, state: RIMState | None = None) -> RIMState:
        if state is None:
            state = self.initial_state(x.shape[0])
        h, c = state
        gx = self.input_gates(x.transpose(0, 1))
        h_new, c_new = self.step(gx, h.transpose(0, 1), c.transpose(0, 1))
        return h_new.transpose(0, 1).contiguous(), c_new.transpose(0, 1).contiguous()

    def extra_repr(self) -> str:
        return f"num_mechanisms={self.num_mechanisms}, input_size={self.input_size}, hidden_size={self.hidden_size}"


def _attention_layout(qkv: torch.Tensor, heads: tuple[int, int, int]) -> tuple[torch.Tensor, ...]:
    """Queries ``[B*nh, dk, K]``, keys ``[B*nh, K, dk]``, values ``[B*nh, dv, K]`` of ``qkv [K, B, W]``."""
    num_heads, dk, dv = heads
    k, batch, _ = qkv.shape
    q, key, val = qkv.split([num_heads * dk, num_heads * dk, num_heads * dv], dim=-1)
    return (
        q.reshape(k, batch * num_heads, dk).permute(1, 2, 0),
        key.reshape(k, batch * num_heads, dk).transpose(0, 1),
        val.reshape(k, batch * num_heads, dv).permute(1, 2, 0),
    )


class _OptionRIMRecurrence(torch.autograd.Function):
    """``RIMCell._step`` over T steps for the option selector, with backpropagation through time written out.

    The step is op-count bound (mechanisms of 6 units): autograd records some forty
    nodes per step and accumulates each weight's gradient step by step. Here the
    forward records nothing, the backward takes about as many ops as the forward, and
    every weight gradient is one batched matmul over all steps. Same maths as
    ``_step``, which stays the reference (``tests/models/test_rim.py``) and serves
    SepComm and episode resets.

    Inputs: input gates ``[T, K, B, 4H]``, active masks ``[T, K, B, 1]`` (bool),
    ``h0``, ``c0`` ``[K, B, H]``, the LSTM's ``weight_hh`` and the communication
    weights of ``_comm_weights``. Outputs: ``h`` of every step ``[T, K, B, H]``, final ``h``, ``c``.
    """

    @staticmethod
    def forward(ctx, gx, masks, h0, c0, weight_hh, w_qkv, b_qkv, w_out, b_out, heads):
        steps, k, batch, four_h = gx.shape
        hidden_size = four_h // 4
        activations = gx.new_empty(steps, k, batch, four_h)  # i, f, o (sigmoid) and g (tanh)
        cells = gx.new_empty(steps + 1, k, batch, hidden_size)  # c before each step, then the last
        tanh_cells = gx.new_empty(steps, k, batch, hidden_size)
        mixed = gx.new_empty(steps, k, batch, hidden_size)  # h_mix: new h where active, kept h elsewhere
        qkvs = gx.new_empty(steps, k, batch, w_qkv.shape[-1])
        attentions, reads = [], []
        hidden = gx.new_empty(steps, k, batch, hidden_size)
        cells[0] = c0
        h = h0
        for t in range(steps):
            gates = torch.baddbmm(gx[t], h, weight_hh, out=activations[t])
            gates[..., : 3 * hidden_size].sigmoid_()
            gates[..., 3 * hidden_size :].tanh_()
            i, f, o, g = gates.split(hidden_size, dim=-1)
            c_lstm = torch.addcmul(f * cells[t], i, g)
            torch.tanh(c_lstm, out=tanh_cells[t])
            torch.where(masks[t], o * tanh_cells[t], h, out=mixed[t])
            qkv = torch.baddbmm(b_qkv, mixed[t], w_qkv, out=qkvs[t])
            q, key, val = _attention_layout(qkv, heads)
            attention = torch.softmax(torch.bmm(key, q), dim=1)
            read = torch.bmm(val, attention).permute(2, 0, 1).reshape(k, batch, -1)
            update = torch.baddbmm(b_out, read, w_out)
            torch.where(masks[t], mixed[t] + update, h, out=hidden[t])
            torch.where(masks[t], c_lstm, cells[t], out=cells[t + 1])
            h = hidden[t]
            attentions.append(attention)
            reads.append(read)
        ctx.heads = heads
        ctx.save_for_backward(
            masks, h0, weight_hh, w_qkv, w_out, activations, cells, tanh_cells, mixed, qkvs,
            torch.stack(attentions), torch.stack(reads), hidden,
        )  # fmt: skip
        return hidden, hidden[-1].clone(), cells[steps].clone()

    @staticmethod
    @torch.autograd.function.once_differentiable
    def backward(ctx, d_hidden, d_h_last, d_c_last):
        (masks, h0, weight_hh, w_qkv, w_out, activations, cells, tanh_cells, mixed, qkvs, attentions, reads,
         hidden) = ctx.saved_tensors  # fmt: skip
        steps, k, batch, hidden_size = hidden.shape
        active = masks.to(hidden.dtype)
        inactive = 1.0 - active
        i, f, o, g = activations.split(hidden_size, dim=-1)
        # d(gate pre-activations) = [dc, dc, dh, dc] * scale, dc picking up dh * o * (1 - tanh(c)^2).
        scale = torch.cat(
            [g * i * (1 - i), cells[:-1] * f * (1 - f), tanh_cells * o * (1 - o), i * (1 - g * g)], dim=-1
        ).view(steps, k, batch, 4, hidden_size)
        dc_from_dh = o * (1 - tanh_cells * tanh_cells)
        dh = torch.zeros_like(h0) if d_h_last is None else d_h_last
        dc = torch.zeros_like(h0) if d_c_last is None else d_c_last
        w_hh_t, w_qkv_t, w_out_t = weight_hh.transpose(1, 2), w_qkv.transpose(1, 2), w_out.transpose(1, 2)
        d_gates = hidden.new_empty(steps, k, batch, 4, hidden_size)
        d_qkvs = torch.empty_like(qkvs)
        d_updates = torch.empty_like(hidden)
        num_heads, dk, dv = ctx.heads
        for t in range(steps - 1, -1, -1):
            if d_hidden is not None:
                dh = dh + d_hidden[t]
            # h' = where(active, h_mix + update, h); c' = where(active, c_lstm, c)
            d_update = torch.mul(dh, active[t], out=d_updates[t])
            dh_prev = dh * inactive[t]
            dc_lstm = dc * active[t]
            dc_prev = dc * inactive[t]
            # update = b_out + read @ w_out, read = val @ attention, attention = softmax(key @ q)
            q, key, val = _attention_layout(qkvs[t], ctx.heads)
            attention = attentions[t]
            d_read = torch.bmm(d_update, w_out_t).reshape(k, batch * num_heads, dv).permute(1, 2, 0)
            d_val = torch.bmm(d_read, attention.transpose(1, 2))
            d_attention = torch.bmm(val.transpose(1, 2), d_read)
            d_logits = attention * (d_attention - (d_attention * attention).sum(dim=1, keepdim=True))
            d_key = torch.bmm(d_logits, q.transpose(1, 2))
            d_q = torch.bmm(key.transpose(1, 2), d_logits)
            d_qkv = d_qkvs[t]
            d_qkv[..., : num_heads * dk].copy_(d_q.permute(2, 0, 1).reshape(k, batch, -1))
            d_qkv[..., num_heads * dk : 2 * num_heads * dk].copy_(d_key.transpose(0, 1).reshape(k, batch, -1))
            d_qkv[..., 2 * num_heads * dk :].copy_(d_val.permute(2, 0, 1).reshape(k, batch, -1))
            dh_mix = torch.baddbmm(d_update, d_qkv, w_qkv_t)  # the residual path and the queries, keys, values
            # h_mix = where(active, h_lstm, h)
            dh_lstm = dh_mix * active[t]
            dh_prev = torch.addcmul(dh_prev, dh_mix, inactive[t])
            # the LSTM step
            dc_lstm = torch.addcmul(dc_lstm, dh_lstm, dc_from_dh[t])
            d_gates_t = d_gates[t]
            torch.mul(scale[t], dc_lstm.unsqueeze(2), out=d_gates_t)
            torch.mul(scale[t, :, :, 2], dh_lstm, out=d_gates_t[:, :, 2])
            dc = torch.addcmul(dc_prev, dc_lstm, f[t])
            dh = torch.baddbmm(dh_prev, d_gates_t.flatten(2), w_hh_t)
        d_gates = d_gates.view(steps, k, batch, 4 * hidden_size)

        def over_steps(x: torch.Tensor) -> torch.Tensor:  # [T, K, B, n] -> [K, T*B, n]
            return x.transpose(0, 1).reshape(k, steps * batch, x.shape[-1])

        h_before = torch.cat([h0.unsqueeze(0), hidden[:-1]])
        d_weight_hh = torch.bmm(over_steps(h_before).transpose(1, 2), over_steps(d_gates))
        d_w_qkv = torch.bmm(over_steps(mixed).transpose(1, 2), over_steps(d_qkvs))
        d_b_qkv = d_qkvs.sum(dim=(0, 2)).unsqueeze(1)
        d_w_out = torch.bmm(over_steps(reads).transpose(1, 2), over_steps(d_updates))
        d_b_out = d_updates.sum(dim=(0, 2)).unsqueeze(1)
        return d_gates, None, dh, dc, d_weight_hh, d_w_qkv, d_b_qkv, d_w_out, d_b_out, None


class RIMCell(nn.Module):
    """K recurrent independent mechanisms, top-k active, with sparse communication.

    Args:
        input_size: size of the encoded observation ``x``.
        hidden_size: hidden size per mechanism (H; thesis default 6).
        num_mechanisms: number of mechanisms K ("IM"; thesis default 4).
        top_k: number of active mechanisms per step (k_A; thesis default 3).
        selector: ``"option"`` (SOC, eq. 3.21) or ``"standard"`` (A2C-RIM, Goyal et al.).
        num_options: number of options (rows of ``W^P``); required by the option selector.
        value_size: size of the value projection ``W^V x`` each mechanism reads (thesis 32).
        input_key_size: key/query size of the standard selector's input attention.
        comm_num_heads: heads of the communication attention (eq. 3.22).
        comm_key_size: key/query size per communication head.
        comm_value_size: value size per communication head (default ``hidden_size``);
            the heads are concatenated and projected back to ``hidden_size`` per
            mechanism before the residual.
        joint_p: JointP ablation: one ``W^P`` row (``[1, K]``) shared by all options.
        sep_v: SepV ablation: one ``W^V`` per option, chosen per sample by the option.
        sep_comm: SepComm ablation: communication weights per option, chosen per sample.

    ``forward`` returns ``(output [B, K*H], (h, c), info)``; ``info`` holds
    ``"active"`` ``[B, K]`` bool, ``"scores"`` ``[B, K]`` (option selector:
    ``softmax(W^P[omega])``; standard selector: attention weight on the real input) and,
    for the option selector, ``"factored_state"`` ``[B, K*value_size]``.
    """

    def __init__(
        self,
        input_size: int,
        hidden_size: int = 6,
        num_mechanisms: int = 4,
        top_k: int = 3,
        selector: str = "option",
        num_options: int | None = 3,
        value_size: int = 32,
        input_key_size: int = 64,
        comm_num_heads: int = 4,
        comm_key_size: int = 32,
        comm_value_size: int | None = None,
        joint_p: bool = False,
        sep_v: bool = False,
        sep_comm: bool = False,
    ) -> None:
        super().__init__()
        input_size = _check_positive("input_size", input_size)
        hidden_size = _check_positive("hidden_size", hidden_size)
        num_mechanisms = _check_positive("num_mechanisms", num_mechanisms)
        if isinstance(top_k, bool) or not isinstance(top_k, Integral) or not 1 <= top_k <= num_mechanisms:
            raise ValueError(f"top_k must be an integer between 1 and num_mechanisms ({num_mechanisms}), got {top_k!r}")
        top_k = int(top_k)
        if selector not in SELECTORS:
            raise ValueError(f"selector must be one of {SELECTORS}, got {selector!r}")
        value_size = _check_positive("value_size", value_size)
        input_key_size = _check_positive("input_key_size", input_key_size)
        comm_num_heads = _check_positive("comm_num_heads", comm_num_heads)
        comm_key_size = _check_positive("comm_key_size", comm_key_size)
        if comm_value_size is None:
            comm_value_size = hidden_size
        comm_value_size = _check_positive("comm_value_size", comm_value_size)
        if selector == "option":
            if num_options is None:
                raise ValueError("num_options is required by selector='option' (the rows of W^P)")
            num_options = _check_positive("num_options", num_options)
        else:
            for name, flag in (("joint_p", joint_p), ("sep_v", sep_v), ("sep_comm", sep_comm)):
                if flag:
                    raise ValueError(
                        f"{name}=True is an option ablation and needs selector='option', got selector={selector!r}"
                    )
            num_options = None

        self.input_size = input_size
        self.hidden_size = hidden_size
        self.num_mechanisms = num_mechanisms
        self.top_k = top_k
        self.selector = selector
        self.num_options = num_options
        self.value_size = value_size
        self.input_key_size = input_key_size
        self.comm_num_heads = comm_num_heads
        self.comm_key_size = comm_key_size
        self.comm_value_size = comm_value_size
        self.joint_p = joint_p
        self.sep_v = sep_v
        self.sep_comm = sep_comm

        k = num_mechanisms
        if selector == "option":
            # W^P: option -> mechanism look-up table (eq. 3.21). A Parameter, so it learns.
            self.option_table = nn.Parameter(torch.randn(1 if joint_p else num_options, k))
            if sep_v:
                self.value_proj = GroupLinear(num_options, input_size, value_size)
            else:
                self.value_proj = nn.Linear(input_size, value_size)
        else:
            self.input_query = GroupLinear(k, hidden_size, input_key_size)
            self.input_key = nn.Linear(input_size, input_key_size)
            self.input_value = nn.Linear(input_size, value_size)

        self.lstm = GroupLSTMCell(k, value_size, hidden_size)

        qkv = comm_num_heads * (2 * comm_key_size + comm_value_size)
        if sep_comm:
            self.comm_qkv = IndexedGroupLinear(num_options, k, hidden_size, qkv)
            self.comm_out = IndexedGroupLinear(num_options, k, comm_num_heads * comm_value_size, hidden_size)
        else:
            self.comm_qkv = GroupLinear(k, hidden_size, qkv)
            self.comm_out = GroupLinear(k, comm_num_heads * comm_value_size, hidden_size)

    # ------------------------------------------------------------------ public API

    @property
    def output_size(self) -> int:
        """Size of the output: the concatenated mechanism hidden states, K*H."""
        return self.num_mechanisms * self.hidden_size

    @property
    def factored_state_size(self) -> int:
        """Size of the factored state fed to SOC's termination network, K*value_size."""
        return self.num_mechanisms * self.value_size

    def initial_state(self, batch_size: int) -> RIMState:
        """Zeros ``(h, c)``, each ``[batch_size, K, H]`` (never random)."""
        return self.lstm.initial_state(batch_size)

    def mechanism_selection(self) -> tuple[torch.Tensor, torch.Tensor]:
        """Per option: scores ``softmax(W^P)`` ``[O, K]`` and the active mask ``[O, K]``.

        The option selector's choice depends on the option only, so this table is the
        whole selection (thesis Fig. 5-5, mechanism selection per option).
        """
        self._require_option_selector("mechanism_selection")
        scores, mask = self._selection_table()
        if self.joint_p:
            scores = scores.expand(self.num_options, -1)
            mask = mask.expand(self.num_options, -1)
        return scores, mask

    def factored_state_all_options(self, x: torch.Tensor) -> torch.Tensor:
        """The factored state of every option: ``[*, in]`` -> ``[*, O, K*value_size]``.

        It does not depend on the recurrent state, so no LSTM runs: the learner gets
        ``beta(s', omega)`` for every ``omega`` from one call.
        """
        self._require_option_selector("factored_state_all_options")
        scores, mask = self.mechanism_selection()  # [O, K]
        if self.sep_v:
            values = self.value_proj.forward_shared(x)  # [*, O, V]
        else:
            values = self.value_proj(x).unsqueeze(-2)  # [*, 1, V]
        weighted = torch.where(mask.unsqueeze(-1), scores.unsqueeze(-1) * values.unsqueeze(-2), 0.0)
        return weighted.flatten(-2)

    def forward(
        self, x: torch.Tensor, state: RIMState | None = None, option: torch.Tensor | None = None
    ) -> tuple[torch.Tensor, RIMState, dict[str, torch.Tensor]]:
        """One step. ``x`` ``[B, in]``, ``state`` ``(h, c)`` each ``[B, K, H]`` (None: zeros),
        ``option`` ``[B]`` long (option selector; ignored by the standard selector).

        Returns ``(output [B, K*H], (h, c), info)`` with ``info`` values ``[B, ...]``.
        """
        if x.dim() != 2:
            raise ValueError(f"x must have shape [B, {self.input_size}], got {tuple(x.shape)}")
        if option is not None and option.dim() != 1:
            raise ValueError(f"option must have shape [B], got {tuple(option.shape)}")
        out, new_state, info = self.forward_sequence(
            x.unsqueeze(1), state, None if option is None else option.unsqueeze(1)
        )
        return out.squeeze(1), new_state, {key: value.squeeze(1) for key, value in info.items()}

    def forward_sequence(
        self,
        x: torch.Tensor,
        state: RIMState | None = None,
        option: torch.Tensor | None = None,
        reset: torch.Tensor | None = None,
    ) -> tuple[torch.Tensor, RIMState, dict[str, torch.Tensor]]:
        """Unroll over time. ``x`` ``[B, T, in]``, ``option`` ``[B, T]`` long (option
        selector; ignored by the standard selector),
        ``reset`` ``[B, T]`` bool or None: True at ``t`` means an episode starts at ``t``,
        so the state is zeroed before step ``t``.

        Returns ``(outputs [B, T, K*H], final (h, c), info)`` with ``info`` values
        ``[B, T, ...]``. Only the recurrence loops over T; everything else is batched.
        """
        option = self._check_sequence(x, option, reset)
        batch, steps, _ = x.shape
        if state is None:
            state = self.initial_state(batch)
        h = state[0].transpose(0, 1).contiguous()  # [K, B, H]
        c = state[1].transpose(0, 1).contiguous()
        keep = self._keep_masks(reset, steps, h.dtype)
        if self.selector == "option":
            hidden, (h, c), info = self._unroll_option(x, option, h, c, keep)
        else:
            hidden, (h, c), info = self._unroll_standard(x, h, c, keep)
        out = hidden.permute(2, 0, 1, 3).reshape(batch, steps, self.output_size)
        final = (h.transpose(0, 1).contiguous(), c.transpose(0, 1).contiguous())
        return out, final, info

    # ------------------------------------------------------------------ internals

    def _check_sequence(
        self, x: torch.Tensor, option: torch.Tensor | None, reset: torch.Tensor | None
    ) -> torch.Tensor | None:
        """Validate ``forward_sequence``'s inputs; returns the options as long (None for the standard selector)."""
        if x.dim() != 3 or x.shape[-1] != self.input_size:
            raise ValueError(f"x must have shape [B, T, {self.input_size}], got {tuple(x.shape)}")
        batch, steps, _ = x.shape
        if reset is not None and reset.shape != (batch, steps):
            raise ValueError(f"reset must have shape {(batch, steps)}, got {tuple(reset.shape)}")
        if self.selector != "option":
            return None
        if option is None:
            raise ValueError("option is required by selector='option' (one option index per sample)")
        if option.shape != (batch, steps):
            raise ValueError(f"option must have shape {(batch, steps)}, got {tuple(option.shape)}")
        return option.long()

    @staticmethod
    def _keep_masks(reset: torch.Tensor | None, steps: int, dtype: torch.dtype) -> list[torch.Tensor | None]:
        """Per step, the mask ``[1, B, 1]`` that zeroes the state where an episode starts; None at steps without one."""
        if reset is None:
            return [None] * steps
        keep = (~reset.bool()).t().to(dtype).view(steps, 1, reset.shape[0], 1)
        return [keep[t] if starts else None for t, starts in enumerate(reset.any(0).tolist())]

    def _unroll_option(
        self, x: torch.Tensor, option: torch.Tensor, h: torch.Tensor, c: torch.Tensor, keep: list[torch.Tensor | None]
    ) -> tuple[torch.Tensor, RIMState, dict[str, torch.Tensor]]:
        """SOC's recurrence: the selection ignores the state, so every step's is computed before the loop.

        Mechanism-major state in and out; returns every step's ``h``, ``[T, K, B, H]``.
        """
        comm = self._comm_weights()
        options = option.t().contiguous() if self.sep_comm else None  # [T, B]
        gx, masks, info = self._prepare_option(x, option)
        if not self.sep_comm and all(keep_t is None for keep_t in keep):
            heads = (self.comm_num_heads, self.comm_key_size, self.comm_value_size)
            hidden, h, c = _OptionRIMRecurrence.apply(gx, masks, h, c, self.lstm.weight_hh, *comm, heads)
            return hidden, (h, c), info
        hidden = []
        # unbind, not gx[t]: indexing's backward fills a zero tensor of all steps per step.
        for t, (gx_t, mask_t, keep_t) in enumerate(zip(gx.unbind(0), masks.unbind(0), keep, strict=True)):
            if keep_t is not None:
                h, c = h * keep_t, c * keep_t
            h, c = self._step(gx_t, mask_t, h, c, comm, None if options is None else options[t])
            hidden.append(h)
        return torch.stack(hidden), (h, c), info

    def _unroll_standard(
        self, x: torch.Tensor, h: torch.Tensor, c: torch.Tensor, keep: list[torch.Tensor | None]
    ) -> tuple[torch.Tensor, RIMState, dict[str, torch.Tensor]]:
        """A2C-RIM's recurrence: each step selects from the state before it (Goyal et al.'s input attention).

        Mechanism-major state in and out; returns every step's ``h``, ``[T, K, B, H]``.
        """
        comm = self._comm_weights()
        pre = {key: value if key == "g_null" else value.unbind(0) for key, value in self._prepare_standard(x).items()}
        hidden, masks, probs = [], [], []
        for t, keep_t in enumerate(keep):
            if keep_t is not None:
                h, c = h * keep_t, c * keep_t
            mask_t, gx_t, p_t = self._standard_select(h, pre, t)
            h, c = self._step(gx_t, mask_t, h, c, comm, None)
            hidden.append(h)
            masks.append(mask_t)
            probs.append(p_t)
        info = {
            "active": torch.stack(masks).squeeze(-1).permute(2, 0, 1),
            "scores": torch.stack(probs).squeeze(-1).permute(2, 0, 1),
        }
        return torch.stack(hidden), (h, c), info

    def _require_option_selector(self, what: str) -> None:
        if self.selector != "option":
            raise ValueError(f"{what} needs selector='option', this cell has selector={self.selector!r}")

    def _selection_table(self) -> tuple[torch.Tensor, torch.Tensor]:
        """``softmax(W^P)`` and its top-k mask, one row per row of ``W^P``."""
        scores = torch.softmax(self.option_table, dim=-1)
        top = torch.topk(scores, self.top_k, dim=-1).indices
        return scores, torch.zeros_like(scores, dtype=torch.bool).scatter_(-1, top, True)

    def _comm_weights(self) -> tuple[torch.Tensor, ...]:
        """Communication weights in the loop's layout, computed once per call.

        The ``1/sqrt(d)`` of eq. 3.22 is folded into the query columns here, which
        saves one op per step.
        """
        heads, dk = self.comm_num_heads, self.comm_key_size
        width = heads * (2 * dk + self.comm_value_size)
        column_scale = self.comm_qkv.weight.new_ones(width)
        column_scale[: heads * dk] = 1.0 / math.sqrt(dk)
        if self.sep_comm:
            w_qkv, b_qkv = self.comm_qkv.stacked()
            w_out, b_out = self.comm_out.stacked()
            column_scale = column_scale.repeat(self.num_options)
        else:
            w_qkv, b_qkv = self.comm_qkv.weight, self.comm_qkv.bias.unsqueeze(1)
            w_out, b_out = self.comm_out.weight, self.comm_out.bias.unsqueeze(1)
        return w_qkv * column_scale, b_qkv * column_scale, w_out, b_out

    def _prepare_option(
        self, x: torch.Tensor, option: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor, dict[str, torch.Tensor]]:
        """Option attention (eq. 3.21) and the LSTM input gates for all steps at once."""
        batch, steps, _ = x.shape
        k = self.num_mechanisms
        table_scores, table_mask = self._selection_table()  # [P, K], P = 1 under JointP
        row = torch.zeros_like(option) if self.joint_p else option
        scores = table_scores[row]  # [B, T, K]
        mask = table_mask[row]  # [B, T, K]
        if self.sep_v:
            all_values = self.value_proj.forward_shared(x)  # [B, T, O, V]
            idx = option.view(batch, steps, 1, 1).expand(batch, steps, 1, self.value_size)
            values = torch.gather(all_values, 2, idx).squeeze(2)  # [B, T, V]
        else:
            values = self.value_proj(x)  # [B, T, V]
        factored = torch.where(mask.unsqueeze(-1), scores.unsqueeze(-1) * values.unsqueeze(-2), 0.0)
        # The LSTM input half for every step: [K, B*T, V] -> [T, K, B, 4H].
        gx = self.lstm.input_gates(factored.view(batch * steps, k, self.value_size).transpose(0, 1))
        gx = gx.view(k, batch, steps, -1).permute(2, 0, 1, 3).contiguous()
        masks = mask.permute(1, 2, 0).unsqueeze(-1).contiguous()  # [T, K, B, 1]
        info = {"active": mask, "scores": scores, "factored_state": factored.flatten(-2)}
        return gx, masks, info

    def _prepare_standard(self, x: torch.Tensor) -> dict[str, torch.Tensor]:
        """State-independent half of Goyal et al.'s input attention, for all steps.

        Mechanism k's query is ``q_k = h_k Wq_k + bq_k``. Softmax over ``[null, real]``
        is ``sigmoid(s_real - s_null)`` with ``s_real - s_null = q_k . d / sqrt(dk)``,
        ``d = key(x) - key(0)``, so ``q_k . d = h_k . (Wq_k d) + bq_k . d``: both terms
        but the final dot product are precomputed here. Likewise, the LSTM input map is
        linear, so the attended value's input gates are ``G(v_null) + p * G(v_real - v_null)``.
        """
        batch, steps, _ = x.shape
        k, n = self.num_mechanisms, batch * steps
        null = x.new_zeros(1, self.input_size)
        key_diff = (self.input_key(x) - self.input_key(null)) * (1.0 / math.sqrt(self.input_key_size))
        key_diff = key_diff.reshape(1, n, self.input_key_size)  # [1, N, dk]
        query = self.input_query
        h_dir = torch.matmul(key_diff, query.weight.transpose(1, 2))  # [K, N, H]
        offset = torch.matmul(key_diff, query.bias.unsqueeze(-1))  # [K, N, 1]
        v_null = self.input_value(null)  # [1, V]
        v_diff = self.input_value(x).reshape(1, n, self.value_size) - v_null  # [1, N, V]
        g_null = self.lstm.input_gates(v_null.expand(k, 1, self.value_size))  # [K, 1, 4H]
        g_diff = torch.matmul(v_diff, self.lstm.weight_ih)  # [K, N, 4H]

        def per_step(tensor: torch.Tensor) -> torch.Tensor:  # [K, B*T, *] -> [T, K, B, *]
            return tensor.view(k, batch, steps, -1).permute(2, 0, 1, 3).contiguous()

        return {"h_dir": per_step(h_dir), "offset": per_step(offset), "g_null": g_null, "g_diff": per_step(g_diff)}

    def _standard_select(
        self, h: torch.Tensor, pre: dict[str, torch.Tensor], t: int
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Goyal et al.'s input attention for one step: queries from the previous state.

        Returns the active mask ``[K, B, 1]``, the LSTM input gates ``[K, B, 4H]`` and
        the attention on the real input ``[K, B, 1]``.
        """
        logit = (h * pre["h_dir"][t]).sum(-1, keepdim=True) + pre["offset"][t]  # s_real - s_null
        p_real = torch.sigmoid(logit)
        top = torch.topk(logit, self.top_k, dim=0).indices
        mask = torch.zeros_like(logit, dtype=torch.bool).scatter_(0, top, True)
        gx = torch.addcmul(pre["g_null"], p_real, pre["g_diff"][t])
        return mask, gx, p_real

    def _step(
        self,
        gx: torch.Tensor,
        mask: torch.Tensor,
        h: torch.Tensor,
        c: torch.Tensor,
        comm: tuple[torch.Tensor, ...],
        option: torch.Tensor | None,
    ) -> RIMState:
        """LSTM for all mechanisms, then sparse communication (eq. 3.22); mechanism-major.

        Inactive mechanisms' new values are discarded by ``torch.where`` (exact state,
        no gradient); others read their kept state, not the discarded update.
        """
        k, batch, _ = h.shape
        h_lstm, c_lstm = self.lstm.step(gx, h, c)
        h_mix = torch.where(mask, h_lstm, h)

        w_qkv, b_qkv, w_out, b_out = comm
        heads, dk, dv = self.comm_num_heads, self.comm_key_size, self.comm_value_size
        qkv = torch.baddbmm(b_qkv, h_mix, w_qkv)
        if self.sep_comm:
            qkv = _select_set(qkv, self.num_options, option)
        # Batched over (sample, head); logits laid out [key, query] so that the softmax
        # runs over a non-last dim (several times faster on CPU than a last dim of size K).
        q, key, val = _attention_layout(qkv, (heads, dk, dv))
        attn = torch.softmax(torch.bmm(key, q), dim=1)  # [B*nh, K key, K query]; q is pre-scaled
        read = torch.bmm(val, attn).permute(2, 0, 1).reshape(k, batch, heads * dv)
        update = torch.baddbmm(b_out, read, w_out)
        if self.sep_comm:
            update = _select_set(update, self.num_options, option)

        h_new = torch.where(mask, h_mix + update, h)
        c_new = torch.where(mask, c_lstm, c)
        return h_new, c_new

    def extra_repr(self) -> str:
        parts = [
            f"input_size={self.input_size}",
            f"hidden_size={self.hidden_size}",
            f"num_mechanisms={self.num_mechanisms}",
            f"top_k={self.top_k}",
            f"selector={self.selector!r}",
        ]
        if self.selector == "option":
            parts += [f"num_options={self.num_options}", f"value_size={self.value_size}"]
            parts += [f"{n}=True" for n in ("joint_p", "sep_v", "sep_comm") if getattr(self, n)]
        return ", ".join(parts)
