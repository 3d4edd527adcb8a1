"""The option selector's RIM recurrence over a whole sequence, with its backward pass written out.

A fast path, not a second model: ``RIMCell._step`` is the reference it must equal, value and gradient,
step by step (``tests/models/test_rim.py``); a change to the cell's step changes both places.
"""

from __future__ import annotations

import torch

from soc_rllib.models.layers import attention_layout


class OptionRIMRecurrence(torch.autograd.Function):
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
            q, key, val = attention_layout(qkv, heads)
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
            q, key, val = attention_layout(qkvs[t], ctx.heads)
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
