"""Tests of the RIM cell (soc_rllib/models/rim.py): thesis eqs. 3.21, 3.22 and the A2C-RIM selector.

The batched cell is checked against slow, loop-based computations written straight
from the equations (``reference_step``), in float64 so that agreement is tight.
"""

from __future__ import annotations

import ast
import math
from pathlib import Path

import pytest
import torch
from torch import nn

from soc_rllib.models.layers import GroupLinear, GroupLSTMCell, IndexedGroupLinear
from soc_rllib.models.rim import RIMCell

IN = 10
TOKENS = 5  # under mechanism_inputs="tokens", x holds 5 tokens of 2 features


def one_step(cell: RIMCell, x, state=None, option=None):
    """One step of the cell: a sequence of length one, ``x [B, in]`` and ``option [B]``, squeezed back."""
    out, new_state, info = cell(x.unsqueeze(1), state, None if option is None else option.unsqueeze(1))
    return out.squeeze(1), new_state, {key: value.squeeze(1) for key, value in info.items()}


def lstm_step(cell: GroupLSTMCell, x, state):
    """One step of the grouped LSTM on batch-major ``x [B, K, in]``, state ``(h, c)`` each ``[B, K, H]``."""
    h, c = state
    h_new, c_new = cell.step(cell.input_gates(x.transpose(0, 1)), h.transpose(0, 1), c.transpose(0, 1))
    return h_new.transpose(0, 1), c_new.transpose(0, 1)


def make_cell(selector: str = "option", **kwargs) -> RIMCell:
    """A small cell (2 comm heads, small keys) so that the tests stay fast."""
    defaults = {"input_size": IN, "value_size": 8, "input_key_size": 5, "comm_num_heads": 2, "comm_key_size": 3}
    if kwargs.get("mechanism_inputs") == "tokens":
        defaults["num_tokens"] = TOKENS
    defaults.update(kwargs)
    return RIMCell(selector=selector, **defaults)


def random_state(cell: RIMCell, batch: int, dtype=torch.float32) -> tuple[torch.Tensor, torch.Tensor]:
    shape = (batch, cell.num_mechanisms, cell.hidden_size)
    return torch.randn(shape, dtype=dtype), 2.0 * torch.randn(shape, dtype=dtype)


def options_for(cell: RIMCell, batch: int, steps: int | None = None) -> torch.Tensor | None:
    if cell.selector != "option":
        return None
    shape = (batch,) if steps is None else (batch, steps)
    return torch.randint(0, cell.num_options, shape)


def reference_token_read(cell: RIMCell, x, k: int) -> torch.Tensor:
    """Mechanism k's read of one sample's tokens, from Goyal et al.'s input attention with a parameter query."""
    tokens = [*x.view(cell.num_tokens, -1), torch.zeros_like(x.view(cell.num_tokens, -1)[0])]  # the null token last
    query = cell.mechanism_query[k]
    logits = torch.stack([query @ cell.input_key(t) for t in tokens]) / math.sqrt(cell.TOKEN_KEY_SIZE)
    attention = torch.softmax(logits, dim=0)
    return sum(a * cell.value_proj(t) for a, t in zip(attention, tokens, strict=True))


def reference_step(cell: RIMCell, x, h, c, option):
    """One RIM step from the equations, with explicit loops (no batching tricks).

    Returns (h_new, c_new, active, scores).
    """
    batch, k_mech, hs = h.shape
    top_k = cell.top_k
    if cell.selector == "option":
        rows = torch.zeros_like(option) if cell.joint_p else option
        scores = torch.softmax(cell.option_table[rows], dim=-1)  # eq. 3.21
        if cell.sep_v:
            w, b = cell.value_proj.weight, cell.value_proj.bias
            values = torch.stack([x[i] @ w[option[i]] + b[option[i]] for i in range(batch)])
        elif cell.mechanism_inputs != "tokens":
            values = cell.value_proj(x)
        active = torch.zeros(batch, k_mech, dtype=torch.bool)
        inputs = torch.zeros(batch, k_mech, cell.value_size, dtype=x.dtype)
        for i in range(batch):
            for k in torch.topk(scores[i], top_k).indices.tolist():
                active[i, k] = True
                if cell.mechanism_inputs == "tokens":  # mechanism k's attention over the tokens and the null token
                    read = reference_token_read(cell, x[i], k)
                    inputs[i, k] = scores[i, k] * read
                    continue
                inputs[i, k] = scores[i, k] * values[i]
                if cell.mechanism_inputs == "split":  # only mechanism k's slice of W^V x
                    inputs[i, k] = inputs[i, k] * cell.input_slices[k]
    else:
        null = torch.zeros_like(x)
        keys = torch.stack([cell.input_key(null), cell.input_key(x)], dim=1)  # [B, 2, dk]
        vals = torch.stack([cell.input_value(null), cell.input_value(x)], dim=1)  # [B, 2, V]
        scores = torch.zeros(batch, k_mech, dtype=x.dtype)
        attended = torch.zeros(batch, k_mech, cell.value_size, dtype=x.dtype)
        for k in range(k_mech):
            query = h[:, k] @ cell.input_query.weight[k] + cell.input_query.bias[k]
            logits = (keys @ query.unsqueeze(-1)).squeeze(-1) / math.sqrt(cell.input_key_size)
            attention = torch.softmax(logits, dim=-1)  # over [null, real]
            scores[:, k] = attention[:, 1]
            attended[:, k] = (attention.unsqueeze(-1) * vals).sum(1)
        active = torch.zeros(batch, k_mech, dtype=torch.bool)
        inputs = torch.zeros_like(attended)
        for i in range(batch):
            for k in torch.topk(scores[i], top_k).indices.tolist():
                active[i, k] = True
                inputs[i, k] = attended[i, k]

    lstm = cell.lstm
    h_lstm, c_lstm = torch.zeros_like(h), torch.zeros_like(c)
    for k in range(k_mech):
        gates = inputs[:, k] @ lstm.weight_ih[k] + h[:, k] @ lstm.weight_hh[k] + lstm.bias[k]
        i_g, f_g, o_g, g_g = gates.split(hs, dim=-1)  # gate order i, f, o, g
        c_lstm[:, k] = torch.sigmoid(f_g) * c[:, k] + torch.sigmoid(i_g) * torch.tanh(g_g)
        h_lstm[:, k] = torch.sigmoid(o_g) * torch.tanh(c_lstm[:, k])
    h_mix = torch.where(active.unsqueeze(-1), h_lstm, h)

    heads, dk, dv = cell.comm_num_heads, cell.comm_key_size, cell.comm_value_size
    h_new = h.clone()
    for i in range(batch):
        if cell.sep_comm:
            o = option[i]
            w_qkv, b_qkv = cell.comm_qkv.weight[o], cell.comm_qkv.bias[o]
            w_out, b_out = cell.comm_out.weight[o], cell.comm_out.bias[o]
        else:
            w_qkv, b_qkv = cell.comm_qkv.weight, cell.comm_qkv.bias
            w_out, b_out = cell.comm_out.weight, cell.comm_out.bias
        qkv = torch.stack([h_mix[i, k] @ w_qkv[k] + b_qkv[k] for k in range(k_mech)])  # [K, F]
        q = qkv[:, : heads * dk].reshape(k_mech, heads, dk)
        key = qkv[:, heads * dk : 2 * heads * dk].reshape(k_mech, heads, dk)
        val = qkv[:, 2 * heads * dk :].reshape(k_mech, heads, dv)
        read = torch.zeros(k_mech, heads, dv, dtype=x.dtype)
        for hd in range(heads):
            attention = torch.softmax(q[:, hd] @ key[:, hd].T / math.sqrt(dk), dim=-1)  # eq. 3.22
            read[:, hd] = attention @ val[:, hd]
        for k in range(k_mech):
            if active[i, k]:
                h_new[i, k] = h_mix[i, k] + read[k].reshape(-1) @ w_out[k] + b_out[k]
    c_new = torch.where(active.unsqueeze(-1), c_lstm, c)
    return h_new, c_new, active, scores


# ---------------------------------------------------------------- building blocks


def test_group_linear_applies_a_separate_map_per_group():
    layer = GroupLinear(3, 5, 4)
    x = torch.randn(7, 3, 5)
    expected = torch.stack([x[:, g] @ layer.weight[g] + layer.bias[g] for g in range(3)], dim=1)
    torch.testing.assert_close(layer(x), expected)
    # leading dims are kept
    torch.testing.assert_close(layer(x.view(7, 1, 3, 5)), expected.view(7, 1, 3, 4))
    # forward_shared: every group's map on the same input
    v = torch.randn(7, 5)
    shared = torch.stack([v @ layer.weight[g] + layer.bias[g] for g in range(3)], dim=1)
    torch.testing.assert_close(layer.forward_shared(v), shared)


def test_indexed_group_linear_picks_one_weight_set_per_sample():
    layer = IndexedGroupLinear(3, 2, 5, 4)
    assert layer.weight.shape == (3, 2, 5, 4)
    x = torch.randn(6, 2, 5)
    index = torch.tensor([0, 2, 1, 2, 0, 1])
    expected = torch.stack(
        [
            torch.stack([x[i, g] @ layer.weight[index[i], g] + layer.bias[index[i], g] for g in range(2)])
            for i in range(6)
        ]
    )
    torch.testing.assert_close(layer(x, index), expected)


def test_group_lstm_cell_is_one_torch_lstm_per_mechanism_and_keeps_c_distinct():
    torch.manual_seed(0)
    cell = GroupLSTMCell(3, 5, 4)
    x = torch.randn(6, 3, 5)
    h0, c0 = torch.randn(6, 3, 4), torch.randn(6, 3, 4)
    h1, c1 = lstm_step(cell, x, (h0, c0))
    for k in range(3):
        ref = nn.LSTMCell(5, 4)
        with torch.no_grad():
            # ours is i, f, o, g; torch's is i, f, g, o
            def reorder(w: torch.Tensor) -> torch.Tensor:
                i_, f_, o_, g_ = w.chunk(4, dim=0)
                return torch.cat([i_, f_, g_, o_], dim=0)

            ref.weight_ih.copy_(reorder(cell.weight_ih[k].T))
            ref.weight_hh.copy_(reorder(cell.weight_hh[k].T))
            ref.bias_ih.copy_(reorder(cell.bias[k]))
            ref.bias_hh.zero_()
        h_ref, c_ref = ref(x[:, k], (h0[:, k], c0[:, k]))
        torch.testing.assert_close(h1[:, k], h_ref)
        torch.testing.assert_close(c1[:, k], c_ref)
    assert not torch.allclose(h1, c1)


def test_group_lstm_unroll_equals_a_loop_of_single_steps_in_value_and_gradient():
    """The one unroll of the critics, OC's policy core and beta against a loop of the cell's single steps."""
    torch.manual_seed(0)
    cell = GroupLSTMCell(2, 5, 4)
    x = torch.randn(2, 3, 6, 5, requires_grad=True)  # [K, N, T, in]
    h0, c0 = torch.randn(3, 2, 4, requires_grad=True), torch.randn(3, 2, 4, requires_grad=True)
    weights = torch.randn(2, 3, 6, 4)  # a loss that weighs every step's hidden state differently

    def loss_and_gradients(hidden, final):
        loss = (hidden * weights).sum() + final[0].square().sum() + final[1].sum()
        return torch.autograd.grad(loss, (x, h0, c0, *cell.parameters()))

    hidden, final = cell.unroll(x, (h0, c0))
    unrolled = loss_and_gradients(hidden, final)
    state, steps = (h0, c0), []
    for t in range(x.shape[2]):
        state = lstm_step(cell, x[:, :, t].transpose(0, 1), state)
        steps.append(state[0].transpose(0, 1))
    stepped = loss_and_gradients(torch.stack(steps, dim=2), state)

    assert hidden.shape == (2, 3, 6, 4) and final[0].shape == final[1].shape == (3, 2, 4)
    torch.testing.assert_close(hidden, torch.stack(steps, dim=2))
    torch.testing.assert_close(final, state)
    for grad_unrolled, grad_stepped in zip(unrolled, stepped, strict=True):
        torch.testing.assert_close(grad_unrolled, grad_stepped)


@pytest.mark.parametrize("dtype", [torch.float64, torch.float32])
@pytest.mark.parametrize("groups", [1, 2, 3])
def test_the_fused_unroll_is_the_loops_lstm_in_value_and_gradient(groups, dtype):
    """One torch.lstm over a block-diagonal LSTM: no group reads another's inputs or state, gradients included."""
    torch.manual_seed(1)
    loop = GroupLSTMCell(groups, 5, 4).to(dtype)
    fused = GroupLSTMCell(groups, 5, 4, fused=True).to(dtype)
    fused.load_state_dict(loop.state_dict())  # the same parameters: a checkpoint of either loads into the other
    x = torch.randn(groups, 3, 6, 5, dtype=dtype, requires_grad=True)
    h0 = torch.randn(3, groups, 4, dtype=dtype, requires_grad=True)
    c0 = torch.randn(3, groups, 4, dtype=dtype, requires_grad=True)
    weights = torch.randn(groups, 3, 6, 4, dtype=dtype)

    def run(cell):
        hidden, (h, c) = cell.unroll(x, (h0, c0))
        loss = (hidden * weights).sum() + h.square().sum() + c.sin().sum()
        return hidden, h, c, torch.autograd.grad(loss, (x, h0, c0, *cell.parameters()))

    tolerance = {"rtol": 1e-12, "atol": 1e-12} if dtype == torch.float64 else {"rtol": 1e-5, "atol": 1e-5}
    *values_loop, grads_loop = run(loop)
    *values_fused, grads_fused = run(fused)
    for a, b in zip(values_loop, values_fused, strict=True):
        torch.testing.assert_close(a, b, **tolerance)
    for a, b in zip(grads_loop, grads_fused, strict=True):
        torch.testing.assert_close(a, b, **tolerance)
    if groups > 1:  # group 0's input moves group 0's outputs only
        moved = x.detach().clone()
        moved[0] += 1.0
        with torch.no_grad():
            before, _ = fused.unroll(x.detach(), (h0.detach(), c0.detach()))
            after, _ = fused.unroll(moved, (h0.detach(), c0.detach()))
        assert not torch.allclose(before[0], after[0])
        torch.testing.assert_close(before[1:], after[1:], rtol=0, atol=0)


def test_initial_state_is_zeros_not_random():
    cell = make_cell()
    h, c = cell.initial_state(5)
    assert h.shape == c.shape == (5, 4, 6)
    assert torch.count_nonzero(h) == 0 and torch.count_nonzero(c) == 0
    assert h.data_ptr() != c.data_ptr()


# ---------------------------------------------------------------- the cell


@pytest.mark.parametrize("selector", ["option", "standard"])
def test_shapes_of_one_step_and_of_a_sequence(selector):
    cell = make_cell(selector)
    b, t, k, hs = 5, 7, 4, 6
    out, (h, c), info = one_step(cell, torch.randn(b, IN), None, options_for(cell, b))
    assert out.shape == (b, k * hs) and h.shape == c.shape == (b, k, hs)
    assert info["active"].shape == (b, k) and info["active"].dtype == torch.bool
    assert info["scores"].shape == (b, k)
    out, (h, c), info = cell(torch.randn(b, t, IN), (h, c), options_for(cell, b, t))
    assert out.shape == (b, t, k * hs) and h.shape == c.shape == (b, k, hs)
    assert info["active"].shape == (b, t, k) and info["scores"].shape == (b, t, k)
    if selector == "option":
        assert info["factored_state"].shape == (b, t, k * 8) == (b, t, cell.factored_state_size)
    else:
        assert "factored_state" not in info
    assert cell.output_size == k * hs
    # the output is the concatenation of the mechanisms' hidden states
    torch.testing.assert_close(out[:, -1], h.reshape(b, -1))


@pytest.mark.parametrize("selector", ["option", "standard"])
@pytest.mark.parametrize("top_k", [1, 2, 4])
def test_exactly_top_k_mechanisms_are_active(selector, top_k):
    torch.manual_seed(1)
    cell = make_cell(selector, top_k=top_k)
    _, _, info = cell(torch.randn(6, 5, IN), random_state(cell, 6), options_for(cell, 6, 5))
    assert (info["active"].sum(-1) == top_k).all()


@pytest.mark.parametrize(
    ("selector", "ablation"),
    [
        ("standard", {}),
        ("option", {}),
        ("option", {"joint_p": True}),
        ("option", {"sep_v": True}),
        ("option", {"sep_comm": True}),
        ("option", {"joint_p": True, "sep_v": True, "sep_comm": True}),
        ("option", {"mechanism_inputs": "split"}),
        ("option", {"mechanism_inputs": "split", "sep_v": True}),
        ("option", {"mechanism_inputs": "tokens"}),
        ("option", {"mechanism_inputs": "tokens", "joint_p": True, "sep_comm": True}),
    ],
    ids=[
        "standard",
        "option",
        "joint_p",
        "sep_v",
        "sep_comm",
        "all_ablations",
        "split",
        "split_sep_v",
        "tokens",
        "tokens_joint_p_sep_comm",
    ],
)
def test_step_matches_loop_reference_from_the_equations(selector, ablation):
    torch.manual_seed(2)
    cell = make_cell(selector, **ablation).double()
    x = torch.randn(5, IN, dtype=torch.float64)
    h, c = random_state(cell, 5, torch.float64)
    option = torch.tensor([0, 1, 2, 1, 0]) if selector == "option" else None
    with torch.no_grad():
        _, (h1, c1), info = one_step(cell, x, (h, c), option)
        h_ref, c_ref, active_ref, scores_ref = reference_step(cell, x, h, c, option)
    assert torch.equal(info["active"], active_ref)
    torch.testing.assert_close(info["scores"], scores_ref, rtol=1e-10, atol=1e-12)
    torch.testing.assert_close(h1, h_ref, rtol=1e-10, atol=1e-12)
    torch.testing.assert_close(c1, c_ref, rtol=1e-10, atol=1e-12)


def test_option_selector_picks_top_k_of_softmax_wp_and_ignores_state():
    cell = make_cell("option", top_k=2)
    with torch.no_grad():
        cell.option_table.copy_(torch.tensor([[3.0, 2.0, 0.0, -1.0], [-1.0, 0.0, 2.0, 3.0], [0.0, 4.0, -2.0, 1.0]]))
    option = torch.tensor([0, 1, 2, 0, 1, 2])
    expected = torch.tensor([[1, 1, 0, 0], [0, 0, 1, 1], [0, 1, 0, 1]], dtype=torch.bool)[option]
    for _ in range(2):  # any x and any state: the selection depends on the option only
        _, _, info = one_step(cell, torch.randn(6, IN), random_state(cell, 6), option)
        assert torch.equal(info["active"], expected)
        torch.testing.assert_close(info["scores"], torch.softmax(cell.option_table, -1)[option])
    _scores, mask = cell.mechanism_selection()
    assert torch.equal(mask, expected[:3])
    assert len({tuple(row.tolist()) for row in mask}) == 3  # different options, different sets


def _standard_cell_with_hand_set_attention(alphas: list[float], top_k: int) -> RIMCell:
    """Queries ignore the state (zero weight) and differ by a scale ``alpha_k`` along one
    key direction; the key difference is ``sum(x)`` along that direction. So mechanism k's
    attention on the real input is ``sigmoid(alpha_k * sum(x) / sqrt(dk))``."""
    cell = make_cell("standard", top_k=top_k)
    with torch.no_grad():
        cell.input_query.weight.zero_()
        cell.input_query.bias.zero_()
        cell.input_query.bias[:, 0] = torch.tensor(alphas)
        cell.input_key.weight.zero_()
        cell.input_key.weight[0] = 1.0
    return cell


def test_standard_selector_activates_the_mechanisms_attending_most_to_the_real_input():
    cell = _standard_cell_with_hand_set_attention([1.0, -1.0, 2.0, 0.0], top_k=2)
    x = torch.rand(4, IN) + 0.1  # sum(x) > 0: attention to the real input grows with alpha
    state = random_state(cell, 4)
    _, _, info = one_step(cell, x, state)
    assert torch.equal(info["active"], torch.tensor([[1, 0, 1, 0]] * 4, dtype=torch.bool))
    expected = torch.sigmoid(torch.tensor([1.0, -1.0, 2.0, 0.0]) * x.sum(-1, keepdim=True) / math.sqrt(5))
    torch.testing.assert_close(info["scores"], expected)
    _, _, info = one_step(cell, -x, state)  # sum(x) < 0: the ranking flips
    assert torch.equal(info["active"], torch.tensor([[0, 1, 0, 1]] * 4, dtype=torch.bool))


@pytest.mark.parametrize("selector", ["option", "standard"])
def test_inactive_mechanisms_keep_h_and_c_bit_exactly(selector):
    torch.manual_seed(3)
    cell = make_cell(selector)
    h, c = random_state(cell, 8)
    _, (h1, c1), info = one_step(cell, torch.randn(8, IN), (h, c), options_for(cell, 8))
    inactive = ~info["active"]
    assert inactive.any()
    assert torch.equal(h1[inactive], h[inactive]) and torch.equal(c1[inactive], c[inactive])
    assert not torch.isclose(h1[~inactive], h[~inactive]).all(-1).any()
    assert not torch.isclose(c1[~inactive], c[~inactive]).all(-1).any()


def test_c_is_not_overwritten_by_h():
    """With communication silenced, an active mechanism's h is exactly o * tanh(c): c
    keeps its own values (the public code copied h into c)."""
    torch.manual_seed(4)
    cell = make_cell()
    with torch.no_grad():
        cell.comm_out.weight.zero_()
        cell.comm_out.bias.zero_()
        cell.lstm.bias[:, 6:12] += 3.0  # forget gate open: c accumulates beyond |h| < 1
    _, (h, c), info = cell(torch.randn(4, 6, IN), None, options_for(cell, 4, 6))
    active = info["active"][:, -1]
    assert not torch.isclose(h[active], c[active]).any()
    assert (h[active].abs() < c[active].abs()).all()


@pytest.mark.parametrize("selector", ["option", "standard"])
def test_mechanism_inactive_for_all_samples_gets_zero_lstm_gradient(selector):
    torch.manual_seed(5)
    if selector == "option":
        cell = make_cell("option")
        with torch.no_grad():
            cell.option_table.copy_(torch.tensor([[1.0, 2.0, 3.0, -5.0]] * 3))  # mechanism 3 always off
        option = torch.randint(0, 3, (6,))
        x = torch.randn(6, IN)
    else:
        cell = _standard_cell_with_hand_set_attention([3.0, 2.0, 1.0, -1.0], top_k=3)
        option, x = None, torch.rand(6, IN) + 0.1
    out, (_h, c), info = one_step(cell, x, random_state(cell, 6), option)
    assert not info["active"][:, 3].any() and info["active"][:, :3].all()
    (out.square().sum() + c.square().sum()).backward()
    lstm = cell.lstm
    for p in (lstm.weight_ih, lstm.weight_hh, lstm.bias):
        assert torch.count_nonzero(p.grad[3]) == 0
        assert (p.grad[:3].flatten(1).abs().sum(-1) > 0).all()
    # its own query and its update projection only serve its discarded update
    q_cols = cell.comm_num_heads * cell.comm_key_size
    assert torch.count_nonzero(cell.comm_qkv.weight.grad[3][:, :q_cols]) == 0
    assert torch.count_nonzero(cell.comm_out.weight.grad[3]) == 0
    # its (kept) state is still read by the active mechanisms through keys and values
    assert torch.count_nonzero(cell.comm_qkv.weight.grad[3][:, q_cols:]) > 0


def test_wp_wv_and_per_option_parameters_receive_gradient():
    torch.manual_seed(6)
    cell = make_cell("option", sep_v=True, sep_comm=True)
    option = torch.tensor([[0, 1, 0], [1, 1, 0], [0, 0, 1], [1, 0, 1]])  # option 2 unused
    out, _, info = cell(torch.randn(4, 3, IN), random_state(cell, 4), option)
    (out.square().sum() + info["factored_state"].square().sum()).backward()
    for p in (cell.option_table, cell.value_proj.weight, cell.comm_qkv.weight, cell.comm_out.weight):
        grad = p.grad.flatten(1)
        assert (grad[:2].abs().sum(-1) > 0).all(), "options 0 and 1 were used: they must learn"
        assert torch.count_nonzero(grad[2]) == 0, "option 2 was not used: no gradient"

    shared = make_cell("option")
    out, _, _ = shared(torch.randn(4, 3, IN), None, option)
    out.square().sum().backward()
    assert torch.count_nonzero(shared.option_table.grad[:2]) > 0
    assert torch.count_nonzero(shared.value_proj.weight.grad) > 0


def test_split_inputs_cut_wv_x_into_one_contiguous_near_equal_slice_per_mechanism():
    for value_size, num_mechanisms in ((8, 4), (10, 4), (32, 6), (4, 4)):
        cell = make_cell(
            "option", value_size=value_size, num_mechanisms=num_mechanisms, top_k=1, mechanism_inputs="split"
        )
        slices = cell.input_slices
        assert slices.shape == (num_mechanisms, value_size) and slices.dtype == torch.bool
        assert (slices.sum(0) == 1).all(), "every feature is read by exactly one mechanism"
        sizes = slices.sum(1)
        assert sizes.min() >= value_size // num_mechanisms and sizes.max() - sizes.min() <= 1
        owners = slices.float().argmax(0)
        assert (owners.diff() >= 0).all(), "slices are contiguous, in mechanism order"
    assert "input_slices" not in cell.state_dict(), "a checkpoint of either kind loads into the other"
    assert set(cell.state_dict()) == set(make_cell("option", value_size=4, top_k=1).state_dict())


def test_under_split_inputs_wv_learns_only_from_the_slices_of_the_mechanisms_an_option_reads():
    torch.manual_seed(7)
    cell = make_cell("option", top_k=2, mechanism_inputs="split")
    _, mask = cell.mechanism_selection()
    option = torch.zeros(3, 4, dtype=torch.long)  # option 0 only
    out, _, info = cell(torch.randn(3, 4, IN), random_state(cell, 3), option)
    (out.square().sum() + info["factored_state"].square().sum()).backward()
    feature_grad = cell.value_proj.weight.grad.abs().sum(-1)  # [V]: per output feature of W^V
    read = cell.input_slices[mask[0]].any(0)
    assert (feature_grad[read] > 0).all()
    assert torch.count_nonzero(feature_grad[~read]) == 0, "the slices of mechanisms option 0 does not read"

    whole = make_cell("option", top_k=2)
    out, _, _ = whole(torch.randn(3, 4, IN), random_state(whole, 3), option)
    out.square().sum().backward()
    assert (whole.value_proj.weight.grad.abs().sum(-1) > 0).all(), "whole inputs: every feature is read"


def test_ablations_change_parameter_shapes_and_still_work():
    k, hs, v, o = 4, 6, 8, 3
    qkv_width = 2 * (2 * 3 + hs)
    base = make_cell("option")
    assert isinstance(base.option_table, nn.Parameter) and base.option_table.shape == (o, k)
    assert base.value_proj.weight.shape == (v, IN)
    assert base.comm_qkv.weight.shape == (k, hs, qkv_width)
    assert make_cell("option", joint_p=True).option_table.shape == (1, k)
    assert make_cell("option", sep_v=True).value_proj.weight.shape == (o, IN, v)
    sep_comm = make_cell("option", sep_comm=True)
    assert sep_comm.comm_qkv.weight.shape == (o, k, hs, qkv_width)
    assert sep_comm.comm_out.weight.shape == (o, k, 2 * hs, hs)
    for ablation in ({"joint_p": True, "sep_v": True}, {"joint_p": True, "sep_comm": True}):
        cell = make_cell("option", **ablation)
        out, _, _info = cell(torch.randn(3, 4, IN), None, options_for(cell, 3, 4))
        assert out.shape == (3, 4, k * hs) and torch.isfinite(out).all()
    joint = make_cell("option", joint_p=True)
    _, mask = joint.mechanism_selection()
    assert mask.shape == (o, k) and (mask == mask[0]).all()


def test_sep_comm_with_equal_weight_sets_equals_shared_communication():
    torch.manual_seed(7)
    shared = make_cell("option")
    separate = make_cell("option", sep_comm=True)
    with torch.no_grad():
        for name, p in shared.named_parameters():
            if name.startswith("comm_"):
                separate.get_parameter(name).copy_(p.expand_as(separate.get_parameter(name)))
            else:
                separate.get_parameter(name).copy_(p)
    x, state, option = torch.randn(5, 4, IN), random_state(shared, 5), options_for(shared, 5, 4)
    out_a, (_h_a, c_a), _ = shared(x, state, option)
    out_b, (_h_b, c_b), _ = separate(x, state, option)
    torch.testing.assert_close(out_a, out_b)
    torch.testing.assert_close(c_a, c_b)


@pytest.mark.parametrize("selector", ["option", "standard"])
def test_a_sequence_equals_its_steps_one_at_a_time(selector):
    torch.manual_seed(8)
    cell = make_cell(selector)
    x, option = torch.randn(3, 5, IN), options_for(cell, 3, 5)
    state = random_state(cell, 3)
    out_seq, final_seq, info_seq = cell(x, state, option)
    for t in range(5):
        out, state, info = one_step(cell, x[:, t], state, None if option is None else option[:, t])
        torch.testing.assert_close(out_seq[:, t], out)
        assert torch.equal(info_seq["active"][:, t], info["active"])
    torch.testing.assert_close(final_seq[0], state[0])
    torch.testing.assert_close(final_seq[1], state[1])


def autograd_option_unroll(cell: RIMCell, x, state, option):
    """``forward`` of the option selector as autograd sees ``_step`` step by step (the reference)."""
    batch, steps, _ = x.shape
    h, c = state[0].transpose(0, 1), state[1].transpose(0, 1)
    comm = cell._comm_weights()
    gx, masks, _ = cell._prepare_option(x, option)
    hidden = []
    for t in range(steps):
        h, c = cell._step(gx[t], masks[t], h, c, comm, None)
        hidden.append(h)
    out = torch.stack(hidden).permute(2, 0, 1, 3).reshape(batch, steps, cell.output_size)
    return out, (h.transpose(0, 1), c.transpose(0, 1))


@pytest.mark.parametrize("selection", ["top_k", "sampled"])
@pytest.mark.parametrize("heads, key_size", [(1, 16), (2, 3)])
def test_option_unroll_backward_equals_autograd_through_the_steps(heads, key_size, selection):
    """The hand-written backpropagation through time of the option selector, in value and every gradient."""
    torch.manual_seed(11)
    cell = make_cell("option", comm_num_heads=heads, comm_key_size=key_size, selection=selection).double()
    x = torch.randn(5, 6, IN, dtype=torch.float64, requires_grad=True)
    h0, c0 = (s.requires_grad_() for s in random_state(cell, 5, torch.float64))
    option = options_for(cell, 5, 6)
    weights = torch.randn(5, 6, cell.output_size, dtype=torch.float64)
    inputs = (x, h0, c0, *cell.parameters())

    def value_and_gradients(unroll, loss_of):
        torch.manual_seed(12)  # the same draws of the active sets on both sides when they are sampled
        out, final = unroll(cell, x, (h0, c0), option)
        return out, torch.autograd.grad(loss_of(out, final), inputs)

    for loss_of in (
        lambda out, final: (out * weights).sum() + final[0].square().sum() + final[1].sum(),
        lambda out, final: (out * weights).sum(),  # no gradient into the final state
        lambda out, final: final[1].square().sum(),  # none into the outputs
    ):
        out, grads = value_and_gradients(lambda *a: RIMCell.forward(*a)[:2], loss_of)
        expected_out, expected = value_and_gradients(autograd_option_unroll, loss_of)
        torch.testing.assert_close(out, expected_out, rtol=0, atol=0)
        for grad, reference in zip(grads, expected, strict=True):
            torch.testing.assert_close(grad, reference, rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize(
    "ablation",
    [{}, {"joint_p": True}, {"sep_v": True}, {"mechanism_inputs": "split"}, {"mechanism_inputs": "tokens"}],
    ids=["shared", "joint_p", "sep_v", "split", "tokens"],
)
def test_factored_state_for_all_options_agrees_with_forward(ablation):
    torch.manual_seed(10)
    cell = make_cell("option", **ablation)
    x = torch.randn(4, IN)
    all_options = cell.factored_state_all_options(x)
    assert all_options.shape == (4, 3, cell.factored_state_size)
    _, mask = cell.mechanism_selection()
    for o in range(3):
        _, _, info = one_step(cell, x, random_state(cell, 4), torch.full((4,), o))
        torch.testing.assert_close(all_options[:, o], info["factored_state"])
        blocks = info["factored_state"].view(4, 4, cell.value_size)
        assert torch.count_nonzero(blocks[:, ~mask[o]]) == 0
        read = blocks[:, mask[o]]  # [B, k, V]
        if cell.mechanism_inputs == "split":  # an active mechanism's block holds its own slice only
            slices = cell.input_slices[mask[o]]
            assert torch.count_nonzero(read[:, ~slices]) == 0 and (read[:, slices] != 0).all()
        else:
            assert (read.abs().sum(-1) > 0).all()
    # leading dims: [B, T, in] -> [B, T, O, K*V]
    torch.testing.assert_close(cell.factored_state_all_options(x.view(2, 2, IN)), all_options.view(2, 2, 3, -1))


@pytest.mark.parametrize(
    "ablation",
    [
        {},
        {"joint_p": True},
        {"sep_v": True},
        {"mechanism_inputs": "split"},
        {"mechanism_inputs": "tokens"},
        {"top_k": 2, "selection": "sampled"},
    ],
    ids=["shared", "joint_p", "sep_v", "split", "tokens", "sampled"],
)
def test_the_factored_state_of_each_samples_option_is_every_options_gathered_bit_for_bit(ablation):
    """What beta reads in training: only the option in use's factored state, the same numbers as the gather."""
    torch.manual_seed(11)
    cell = make_cell("option", **ablation)
    x = torch.randn(5, 3, IN)
    options = torch.randint(0, 3, (5, 3))
    torch.manual_seed(12)  # a sampled selection draws: both calls from the same generator state
    every = cell.factored_state_all_options(x)
    torch.manual_seed(12)
    each = cell.factored_state_of(x, options)
    assert each.shape == (5, 3, cell.factored_state_size)
    assert torch.equal(each, every.gather(-2, options[..., None, None].expand(5, 3, 1, every.shape[-1])).squeeze(-2))


def test_sampled_selection_draws_k_mechanisms_a_step_with_their_scores_renormalised_over_them():
    torch.manual_seed(3)
    cell = make_cell("option", top_k=2, selection="sampled")
    option = torch.randint(0, 3, (8, 50))
    with torch.no_grad():
        _, _, info = cell(torch.randn(8, 50, IN), None, option)
    active, scores = info["active"], info["scores"]
    assert (active.sum(-1) == 2).all()
    weights = torch.where(active, cell.option_table[option].exp(), 0.0)
    torch.testing.assert_close(scores, weights / weights.sum(-1, keepdim=True))
    assert len({tuple(row.tolist()) for row in active[option == 0]}) > 1  # one option, sets that change
    _, most_likely = cell.mechanism_selection()  # what the analysis reports: the top-k of the table
    assert torch.equal(most_likely, torch.zeros_like(most_likely).scatter_(-1, cell.option_table.topk(2).indices, True))


def test_sampled_selection_draws_each_mechanism_as_often_as_its_score():
    torch.manual_seed(4)
    cell = make_cell("option", top_k=1, selection="sampled")
    with torch.no_grad():
        cell.option_table.copy_(torch.tensor([[2.0, 1.0, 0.0, -1.0]] * 3))
        _, _, info = cell(torch.randn(400, 50, IN), None, torch.zeros(400, 50, dtype=torch.long))
    frequency = info["active"].double().mean(dim=(0, 1))
    # 20,000 draws: the standard error of each frequency is below 0.0035.
    torch.testing.assert_close(frequency, torch.softmax(cell.option_table[0].double(), -1), rtol=0, atol=0.015)


@pytest.mark.parametrize("selection", ["top_k", "sampled"])
def test_which_logits_of_wp_get_a_gradient_under_each_selection(selection):
    """Fixed top-k: the inactive logit moves too, through the softmax's normalisation alone; sampled: only drawn ones."""
    torch.manual_seed(5)
    cell = make_cell("option", top_k=3, selection=selection)
    out, _, info = cell(torch.randn(1, 1, IN), None, torch.zeros(1, 1, dtype=torch.long))
    out.square().sum().backward()
    drawn = info["active"][0, 0]
    gradient = cell.option_table.grad[0]
    assert (gradient[drawn] != 0).all()
    if selection == "sampled":
        assert torch.count_nonzero(gradient[~drawn]) == 0
        assert gradient.sum().abs() < 1e-6  # a softmax over the drawn set: only their relative weights move
    else:
        assert torch.count_nonzero(gradient[~drawn]) == 1  # 3 of 4 active: the fourth moves all the same


def test_sampled_factored_state_for_all_options_has_k_blocks_per_sample_and_option():
    torch.manual_seed(6)
    cell = make_cell("option", top_k=2, selection="sampled")
    blocks = cell.factored_state_all_options(torch.randn(16, IN)).view(16, 3, 4, cell.value_size)
    assert ((blocks.abs().sum(-1) > 0).sum(-1) == 2).all()


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"top_k": 5}, "top_k"),
        ({"selection": "gumbel"}, "selection"),
        ({"selector": "standard", "selection": "sampled"}, "selection"),
        ({"top_k": 0}, "top_k"),
        ({"selector": "attention"}, "selector"),
        ({"num_options": 0}, "num_options"),
        ({"num_options": None}, "num_options"),
        ({"num_mechanisms": 0}, "num_mechanisms"),
        ({"hidden_size": 0}, "hidden_size"),
        ({"input_size": 0}, "input_size"),
        ({"value_size": -1}, "value_size"),
        ({"comm_num_heads": 0}, "comm_num_heads"),
        ({"comm_key_size": 0}, "comm_key_size"),
        ({"selector": "standard", "sep_v": True}, "sep_v"),
        ({"selector": "standard", "joint_p": True}, "joint_p"),
        ({"selector": "standard", "sep_comm": True}, "sep_comm"),
        ({"selector": "standard", "mechanism_inputs": "split"}, "mechanism_inputs"),
        ({"mechanism_inputs": "halves"}, "mechanism_inputs"),
        ({"mechanism_inputs": "split", "value_size": 3}, "value_size"),
        ({"mechanism_inputs": "tokens"}, "num_tokens"),
        ({"mechanism_inputs": "tokens", "num_tokens": 3}, "num_tokens"),
        ({"mechanism_inputs": "tokens", "num_tokens": 5, "sep_v": True}, "sep_v"),
        ({"selector": "standard", "mechanism_inputs": "tokens", "num_tokens": 5}, "mechanism_inputs"),
        ({"num_tokens": 5}, "num_tokens"),
    ],
)
def test_bad_constructor_arguments_raise_value_error_naming_the_argument(kwargs, name):
    args = {"input_size": IN, **kwargs}
    with pytest.raises(ValueError, match=name):
        RIMCell(**args)


def test_bad_call_arguments_raise_value_error():
    cell = make_cell("option")
    with pytest.raises(ValueError, match="option"):
        cell(torch.randn(2, 3, IN))
    with pytest.raises(ValueError, match="x must"):
        cell(torch.randn(2, IN), None, torch.zeros(2, dtype=torch.long))  # one step is a sequence of one
    with pytest.raises(ValueError, match="x must"):
        cell(torch.randn(2, 3, IN + 1), None, torch.zeros(2, 3, dtype=torch.long))
    with pytest.raises(ValueError, match="selector='option'"):
        make_cell("standard").factored_state_all_options(torch.randn(2, IN))


def test_the_rim_modules_import_only_torch_and_each_other():
    """rim.py, layers.py and the fused recurrence are plain PyTorch: nothing of RLlib or Ray."""
    models = Path(__file__).resolve().parents[2] / "soc_rllib" / "models"
    ours = {"soc_rllib.models.layers", "soc_rllib.models.option_rim_recurrence"}
    for name in ("rim.py", "layers.py", "option_rim_recurrence.py"):
        imported = set()
        for node in ast.walk(ast.parse((models / name).read_text())):
            if isinstance(node, ast.Import):
                imported |= {alias.name for alias in node.names}
            elif isinstance(node, ast.ImportFrom):
                imported.add(node.module or "")
        assert imported <= {"__future__", "math", "numbers", "torch"} | ours, (name, imported)


def _tokens_cell_with_hand_set_attention(scale: float = 300.0) -> RIMCell:
    """Tokens of two features; keys read them as they are. Mechanisms 0 and 1 query feature 0, 2 and 3 feature 1,
    ``scale`` apart: on indicator tokens every softmax weight but the attended token's is exactly 0 in float32.
    Option 0 reads mechanisms 0 and 1, option 1 mechanisms 2 and 3."""
    torch.manual_seed(11)
    cell = make_cell("option", top_k=2, mechanism_inputs="tokens")
    with torch.no_grad():
        cell.input_key.weight.zero_()
        cell.input_key.bias.zero_()
        cell.input_key.weight[0, 0] = cell.input_key.weight[1, 1] = 1.0
        cell.mechanism_query.zero_()
        root = math.sqrt(cell.TOKEN_KEY_SIZE)
        cell.mechanism_query[:2, 0] = cell.mechanism_query[2:, 1] = scale * root
        cell.option_table.copy_(torch.tensor([[3.0, 2.0, -1.0, -2.0], [-2.0, -1.0, 2.0, 3.0], [0.0, 1.0, 2.0, 3.0]]))
    return cell


@pytest.mark.parametrize(("option", "attended"), [(0, 1), (1, 3)])
def test_an_option_whose_mechanisms_attend_to_one_token_gets_no_gradient_from_any_other(option, attended):
    cell = _tokens_cell_with_hand_set_attention()
    tokens = torch.zeros(2, 3, TOKENS, 2)
    tokens[..., 1, 0] = 1.0  # token 1: what mechanisms 0 and 1 look for
    tokens[..., 3, 1] = 1.0  # token 3: what mechanisms 2 and 3 look for
    x = tokens.flatten(-2).requires_grad_()
    attention = cell.token_attention(x)  # [B, T, K, J+1]
    torch.testing.assert_close(attention.sum(-1), torch.ones(2, 3, 4))
    assert (attention[..., :2, 1] == 1).all() and (attention[..., 2:, 3] == 1).all()

    out, _, info = cell(x, random_state(cell, 2), torch.full((2, 3), option))
    (out.square().sum() + info["factored_state"].square().sum()).backward()
    per_token = x.grad.view(2, 3, TOKENS, 2).abs().sum(dim=(0, 1, 3))  # [J]
    assert per_token[attended] > 0
    others = [j for j in range(TOKENS) if j != attended]
    assert torch.count_nonzero(per_token[others]) == 0, "tokens the option's mechanisms do not attend to"
    blocks = info["factored_state"].view(2, 3, 4, cell.value_size)
    assert torch.count_nonzero(blocks[..., ~cell.mechanism_selection()[1][option], :]) == 0


def test_the_null_token_reads_nothing_of_the_observation():
    cell = _tokens_cell_with_hand_set_attention()
    with torch.no_grad():  # every token's key now lies below the null token's (its key is the bias alone)
        cell.input_key.weight.neg_()
        cell.input_key.bias[:2] = 1.0
    x = torch.zeros(4, 1, TOKENS, 2)
    x[..., 0] = x[..., 1] = 1.0
    x = x.flatten(-2).requires_grad_()
    attention = cell.token_attention(x)
    assert (attention[..., -1] == 1).all(), "all attention on the null token"
    out, _, info = cell(x, None, torch.zeros(4, 1, dtype=torch.long))
    (out.square().sum() + info["factored_state"].square().sum()).backward()
    assert torch.count_nonzero(x.grad) == 0
    scores, mask = cell.mechanism_selection()
    expected = torch.where(mask[0, :, None], scores[0, :, None] * cell.value_proj.bias, 0.0).flatten()
    torch.testing.assert_close(info["factored_state"][:, 0], expected.expand(4, -1))  # what the null's value is
    assert cell.value_proj.bias.grad.abs().sum() > 0


def test_token_cells_state_dict_adds_the_queries_and_keys_and_reads_tokens_of_one_size():
    cell = make_cell("option", mechanism_inputs="tokens")
    state = cell.state_dict()
    assert state["mechanism_query"].shape == (4, RIMCell.TOKEN_KEY_SIZE)
    assert state["input_key.weight"].shape == (RIMCell.TOKEN_KEY_SIZE, IN // TOKENS)
    assert state["value_proj.weight"].shape == (cell.value_size, IN // TOKENS)
    again = make_cell("option", mechanism_inputs="tokens")
    again.load_state_dict(state)
    x, option = torch.randn(3, 2, IN), torch.randint(0, 3, (3, 2))
    torch.testing.assert_close(again(x, None, option)[0], cell(x, None, option)[0], rtol=0, atol=0)
    with pytest.raises(ValueError, match="token_attention"):
        make_cell("option").token_attention(torch.randn(2, IN))
