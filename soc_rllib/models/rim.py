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

``selection="sampled"`` (not in the thesis) draws the option selector's active set
afresh at every step instead: k mechanisms without replacement, with probabilities
``softmax(W^P[omega])`` (Gumbel top-k), each active one reading its score renormalised
over the active set. Under the fixed top-k, an inactive mechanism's logit moves only
through the softmax's normalisation, and training never changes which mechanisms an
option reads (``benchmarks/results/state_abstraction.md``); sampled, every mechanism
is sometimes active and its logit moves by how much it helps beside the others drawn.

Ablations of thesis Fig. 5-9: ``joint_p`` (one ``W^P`` row shared by all options),
``sep_v`` (a ``W^V`` per option), ``sep_comm`` (communication weights per option).

``mechanism_inputs="split"`` (not in the thesis) gives mechanism k only its own slice of
``W^V x`` (the V features cut into K near-equal parts) instead of the whole of it. With the
thesis's whole input an option's mask decides which recurrent cells update, not what the
option sees: every active mechanism, and beta through the factored state, reads all of
``W^V x`` (``benchmarks/results/state_abstraction.md`` section 3). Split, an option and its
beta see only the slices of the mechanisms it reads, so its top-k removes information.

``mechanism_inputs="tokens"`` (not in the thesis) reads the observation as a set of tokens
(``soc_rllib.models.tokens``: MiniGrid's cells, an env's groups of features, or single features) and
gives each mechanism its own attention over them and a null token, as the input attention of Goyal et
al. (ICLR 2021) does: mechanism k reads ``sum_j a_kj W^V t_j`` with ``a_k = softmax_j(q_k . W^K t_j)``
over the J tokens and the null token (``t = 0``: it reads only the biases). Departure: ``q_k`` is a
parameter of the mechanism, not computed from its hidden state, so that what a mechanism reads depends
on the observation only, like the option selector's choice: the recurrence keeps its precomputed inputs
and beta gets every option's factored state from one call. An option then sees only the tokens its
active mechanisms attend to: the mask removes parts of the observation, not slices of a projection of
all of it.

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

from soc_rllib.models.layers import (
    GroupLinear,
    GroupLSTMCell,
    IndexedGroupLinear,
    LSTMState,
    attention_layout,
    check_positive,
    select_set,
    uniform_,
)
from soc_rllib.models.option_rim_recurrence import OptionRIMRecurrence

__all__ = ["MECHANISM_INPUTS", "MECHANISM_SELECTIONS", "SELECTORS", "RIMCell", "RIMState"]

RIMState = LSTMState
"""``(h, c)``, each ``[B, K, H]``: hidden and cell state of every mechanism."""

SELECTORS = ("option", "standard")
MECHANISM_SELECTIONS = ("top_k", "sampled")
"""How the option selector picks its active mechanisms: the top-k of ``W^P[omega]`` (thesis eq. 3.21), or k drawn."""
MECHANISM_INPUTS = ("whole", "split", "tokens")
"""What an active mechanism of the option selector reads: all of ``W^V x`` (thesis eq. 3.21), its own slice of it,
or its own attention over the observation's tokens."""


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
        selection: the option selector's active set: ``"top_k"`` (thesis eq. 3.21) or
            ``"sampled"`` (drawn at every step, see the module's docstring).
        mechanism_inputs: what an active mechanism of the option selector reads: ``"whole"``
            ``W^V x`` (thesis eq. 3.21), its ``"split"`` slice of it, or its attention over ``"tokens"``
            (see the module's docstring).
        num_tokens: under ``mechanism_inputs="tokens"``, the J tokens that ``x`` holds, flattened
            (``input_size = J * token size``).

    ``forward`` returns ``(output [B, K*H], (h, c), info)``; ``info`` holds
    ``"active"`` ``[B, K]`` bool, ``"scores"`` ``[B, K]`` (option selector:
    ``softmax(W^P[omega])``; standard selector: attention weight on the real input) and,
    for the option selector, ``"factored_state"`` ``[B, K*value_size]``.
    """

    # Key size of the tokens' attention: a query per mechanism over a few dozen tokens needs no more.
    TOKEN_KEY_SIZE = 16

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
        selection: str = "top_k",
        mechanism_inputs: str = "whole",
        num_tokens: int | None = None,
    ) -> None:
        super().__init__()
        input_size = check_positive("input_size", input_size)
        hidden_size = check_positive("hidden_size", hidden_size)
        num_mechanisms = check_positive("num_mechanisms", num_mechanisms)
        if isinstance(top_k, bool) or not isinstance(top_k, Integral) or not 1 <= top_k <= num_mechanisms:
            raise ValueError(f"top_k must be an integer between 1 and num_mechanisms ({num_mechanisms}), got {top_k!r}")
        top_k = int(top_k)
        if selector not in SELECTORS:
            raise ValueError(f"selector must be one of {SELECTORS}, got {selector!r}")
        if selection not in MECHANISM_SELECTIONS:
            raise ValueError(f"selection must be one of {MECHANISM_SELECTIONS}, got {selection!r}")
        if mechanism_inputs not in MECHANISM_INPUTS:
            raise ValueError(f"mechanism_inputs must be one of {MECHANISM_INPUTS}, got {mechanism_inputs!r}")
        value_size = check_positive("value_size", value_size)
        if mechanism_inputs == "split" and value_size < num_mechanisms:
            raise ValueError(
                f"mechanism_inputs='split' cuts W^V x into one slice per mechanism and needs value_size >= "
                f"num_mechanisms ({num_mechanisms}), got {value_size}"
            )
        input_key_size = check_positive("input_key_size", input_key_size)
        if mechanism_inputs == "tokens":
            if num_tokens is None:
                raise ValueError("mechanism_inputs='tokens' needs num_tokens, the tokens that x holds flattened")
            num_tokens = check_positive("num_tokens", num_tokens)
            if input_size % num_tokens:
                raise ValueError(f"input_size {input_size} is not num_tokens ({num_tokens}) tokens of equal size")
            if sep_v:
                raise ValueError(
                    "sep_v=True gives each option a W^V of the whole input; mechanism_inputs='tokens' "
                    "gives each mechanism its own read, and the two are not combined"
                )
        elif num_tokens is not None:
            raise ValueError(f"num_tokens is for mechanism_inputs='tokens', got mechanism_inputs={mechanism_inputs!r}")
        comm_num_heads = check_positive("comm_num_heads", comm_num_heads)
        comm_key_size = check_positive("comm_key_size", comm_key_size)
        if comm_value_size is None:
            comm_value_size = hidden_size
        comm_value_size = check_positive("comm_value_size", comm_value_size)
        if selector == "option":
            if num_options is None:
                raise ValueError("num_options is required by selector='option' (the rows of W^P)")
            num_options = check_positive("num_options", num_options)
        else:
            for name, value, default in (
                ("selection", selection, "top_k"),
                ("mechanism_inputs", mechanism_inputs, "whole"),
            ):
                if value != default:
                    raise ValueError(f"{name}={value!r} is the option selector's and needs selector='option'")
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
        self.selection = selection
        self.mechanism_inputs = mechanism_inputs
        self.num_tokens = num_tokens

        k = num_mechanisms
        if mechanism_inputs == "split":
            # [K, V]: which features of W^V x each mechanism reads. Not a parameter, not in the state dict.
            owner = torch.arange(value_size) * k // value_size
            self.register_buffer("input_slices", owner == torch.arange(k).unsqueeze(-1), persistent=False)
        if selector == "option":
            # W^P: option -> mechanism look-up table (eq. 3.21). A Parameter, so it learns.
            self.option_table = nn.Parameter(torch.randn(1 if joint_p else num_options, k))
            if sep_v:
                self.value_proj = GroupLinear(num_options, input_size, value_size)
            elif mechanism_inputs == "tokens":
                token_size = input_size // num_tokens
                self.value_proj = nn.Linear(token_size, value_size)  # W^V of each token
                self.input_key = nn.Linear(token_size, self.TOKEN_KEY_SIZE)
                self.mechanism_query = nn.Parameter(torch.empty(k, self.TOKEN_KEY_SIZE))
                uniform_(self.mechanism_query, self.TOKEN_KEY_SIZE)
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
        whole selection (thesis Fig. 5-5, mechanism selection per option). Under
        ``selection="sampled"`` the mask is the most likely set, the top-k of the scores.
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
        if self.selection == "sampled":
            scores, mask = self._sampled_selection(self._rows_for_every_option(x.shape[:-1]))  # [*, O, K]
        else:
            scores, mask = self.mechanism_selection()  # [O, K]
        if self.sep_v:
            values = self.value_proj.forward_shared(x).unsqueeze(-2)  # [*, O, 1, V]
        else:
            values = self._mechanism_values(x).unsqueeze(-3)  # [*, 1, K or 1, V]
        weighted = torch.where(self._reads(mask), scores.unsqueeze(-1) * values, 0.0)
        return weighted.flatten(-2)

    def factored_state_of(self, x: torch.Tensor, options: torch.Tensor) -> torch.Tensor:
        """The factored state of each sample's option ``options [*]`` (long): ``[*, in]`` -> ``[*, K*value_size]``.

        ``factored_state_all_options`` gathered at ``options``, number for number; with a fixed selection and
        shared W^V the other options' products are never formed. Sampled selections and SepV take the gather.
        """
        if self.selection == "sampled" or self.sep_v:
            every = self.factored_state_all_options(x)
            index = options[..., None, None].expand(*options.shape, 1, every.shape[-1])
            return every.gather(-2, index).squeeze(-2)
        scores, mask = self.mechanism_selection()  # [O, K]
        values = self._mechanism_values(x)  # [*, K or 1, V]
        weighted = torch.where(self._reads(mask[options]), scores[options].unsqueeze(-1) * values, 0.0)
        return weighted.flatten(-2)

    def token_attention(self, x: torch.Tensor) -> torch.Tensor:
        """Each mechanism's attention over the tokens of ``x [*, J*D]`` and, last, the null token: ``[*, K, J+1]``.

        Only under ``mechanism_inputs="tokens"``; it depends on the observation alone (the queries are parameters).
        """
        if self.mechanism_inputs != "tokens":
            raise ValueError(
                f"token_attention needs mechanism_inputs='tokens', this cell has {self.mechanism_inputs!r}"
            )
        tokens = x.unflatten(-1, (self.num_tokens, -1))  # [*, J, D]
        scale = 1.0 / math.sqrt(self.TOKEN_KEY_SIZE)
        logits = torch.matmul(self.input_key(tokens), self.mechanism_query.t()).transpose(-1, -2)  # [*, K, J]
        null = (self.mechanism_query @ self.input_key.bias).unsqueeze(-1)  # [K, 1]: the zero token's key is the bias
        logits = torch.cat([logits, null.expand(*logits.shape[:-1], 1)], dim=-1)
        return torch.softmax(logits * scale, dim=-1)

    def forward(
        self,
        x: torch.Tensor,
        state: RIMState | None = None,
        option: torch.Tensor | None = None,
    ) -> tuple[torch.Tensor, RIMState, dict[str, torch.Tensor]]:
        """Unroll over time. ``x`` ``[B, T, in]``, ``option`` ``[B, T]`` long (option
        selector; ignored by the standard selector). A sequence is one episode's: the
        replay never spans two, so no step resets the state.

        Returns ``(outputs [B, T, K*H], final (h, c), info)`` with ``info`` values
        ``[B, T, ...]``. Only the recurrence loops over T; everything else is batched.
        """
        option = self._check_sequence(x, option)
        batch, steps, _ = x.shape
        if state is None:
            state = self.initial_state(batch)
        h = state[0].transpose(0, 1).contiguous()  # [K, B, H]
        c = state[1].transpose(0, 1).contiguous()
        if self.selector == "option":
            hidden, (h, c), info = self._unroll_option(x, option, h, c)
        else:
            hidden, (h, c), info = self._unroll_standard(x, h, c)
        out = hidden.permute(2, 0, 1, 3).reshape(batch, steps, self.output_size)
        final = (h.transpose(0, 1).contiguous(), c.transpose(0, 1).contiguous())
        return out, final, info

    # ------------------------------------------------------------------ internals

    def _check_sequence(self, x: torch.Tensor, option: torch.Tensor | None) -> torch.Tensor | None:
        """Validate ``forward``'s inputs; returns the options as long (None for the standard selector)."""
        if x.dim() != 3 or x.shape[-1] != self.input_size:
            raise ValueError(f"x must have shape [B, T, {self.input_size}], got {tuple(x.shape)}")
        batch, steps, _ = x.shape
        if self.selector != "option":
            return None
        if option is None:
            raise ValueError("option is required by selector='option' (one option index per sample)")
        if option.shape != (batch, steps):
            raise ValueError(f"option must have shape {(batch, steps)}, got {tuple(option.shape)}")
        return option.long()

    def _unroll_option(
        self, x: torch.Tensor, option: torch.Tensor, h: torch.Tensor, c: torch.Tensor
    ) -> tuple[torch.Tensor, RIMState, dict[str, torch.Tensor]]:
        """SOC's recurrence: the selection ignores the state, so every step's is computed before the loop.

        Mechanism-major state in and out; returns every step's ``h``, ``[T, K, B, H]``.
        """
        comm = self._comm_weights()
        options = option.t().contiguous() if self.sep_comm else None  # [T, B]
        gx, masks, info = self._prepare_option(x, option)
        if not self.sep_comm:
            heads = (self.comm_num_heads, self.comm_key_size, self.comm_value_size)
            hidden, h, c = OptionRIMRecurrence.apply(gx, masks, h, c, self.lstm.weight_hh, *comm, heads)
            return hidden, (h, c), info
        hidden = []
        # unbind, not gx[t]: indexing's backward fills a zero tensor of all steps per step.
        for t, (gx_t, mask_t) in enumerate(zip(gx.unbind(0), masks.unbind(0), strict=True)):
            h, c = self._step(gx_t, mask_t, h, c, comm, None if options is None else options[t])
            hidden.append(h)
        return torch.stack(hidden), (h, c), info

    def _unroll_standard(
        self, x: torch.Tensor, h: torch.Tensor, c: torch.Tensor
    ) -> tuple[torch.Tensor, RIMState, dict[str, torch.Tensor]]:
        """A2C-RIM's recurrence: each step selects from the state before it (Goyal et al.'s input attention).

        Mechanism-major state in and out; returns every step's ``h``, ``[T, K, B, H]``.
        """
        comm = self._comm_weights()
        pre = {key: value if key == "g_null" else value.unbind(0) for key, value in self._prepare_standard(x).items()}
        hidden, masks, probs = [], [], []
        for t in range(x.shape[1]):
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

    def _rows_for_every_option(self, batch_shape: torch.Size) -> torch.Tensor:
        """``W^P``'s row of every option for every sample: ``[*batch_shape, O, K]``."""
        rows = self.option_table.expand(self.num_options, -1) if self.joint_p else self.option_table
        return rows.expand(*batch_shape, self.num_options, self.num_mechanisms)

    def _sampled_selection(self, logits: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """k mechanisms per row drawn without replacement from ``softmax(logits)`` (Gumbel top-k).

        Returns the scores, ``softmax`` over the drawn set (0 elsewhere), and the mask, both shaped as ``logits``.
        """
        uniform = torch.rand_like(logits).clamp_(min=torch.finfo(logits.dtype).tiny)
        perturbed = logits.detach() - torch.log(-torch.log(uniform))
        top = torch.topk(perturbed, self.top_k, dim=-1).indices
        mask = torch.zeros_like(logits, dtype=torch.bool).scatter_(-1, top, True)
        scores = torch.softmax(logits.masked_fill(~mask, float("-inf")), dim=-1)
        return scores, mask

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

    def _mechanism_values(self, x: torch.Tensor) -> torch.Tensor:
        """What each mechanism reads of ``x [*, in]`` before its score weighs it: ``W^V x`` for all, ``[*, 1, V]``
        (whole; split masks it per mechanism in ``_reads``), or each mechanism's attended tokens ``[*, K, V]``."""
        if self.mechanism_inputs != "tokens":
            return self.value_proj(x).unsqueeze(-2)
        attention = self.token_attention(x)  # [*, K, J+1]
        values = self.value_proj(x.unflatten(-1, (self.num_tokens, -1)))  # [*, J, V]
        # The null token is t = 0: its value is W^V's bias.
        return torch.matmul(attention[..., :-1], values) + attention[..., -1:] * self.value_proj.bias

    def _reads(self, mask: torch.Tensor) -> torch.Tensor:
        """Which features of ``W^V x`` each mechanism reads, ``[*, K, 1]`` (whole) or ``[*, K, V]`` (split),
        from the active ``mask [*, K]``: an inactive mechanism reads nothing."""
        reads = mask.unsqueeze(-1)
        return reads & self.input_slices if self.mechanism_inputs == "split" else reads

    def _prepare_option(
        self, x: torch.Tensor, option: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor, dict[str, torch.Tensor]]:
        """Option attention (eq. 3.21) and the LSTM input gates for all steps at once."""
        batch, steps, _ = x.shape
        k = self.num_mechanisms
        row = torch.zeros_like(option) if self.joint_p else option
        if self.selection == "sampled":
            scores, mask = self._sampled_selection(self.option_table[row])  # [B, T, K]
        else:
            table_scores, table_mask = self._selection_table()  # [P, K], P = 1 under JointP
            scores = table_scores[row]  # [B, T, K]
            mask = table_mask[row]  # [B, T, K]
        if self.sep_v:
            all_values = self.value_proj.forward_shared(x)  # [B, T, O, V]
            idx = option.view(batch, steps, 1, 1).expand(batch, steps, 1, self.value_size)
            values = torch.gather(all_values, 2, idx)  # [B, T, 1, V]
        else:
            values = self._mechanism_values(x)  # [B, T, K or 1, V]
        factored = torch.where(self._reads(mask), scores.unsqueeze(-1) * values, 0.0)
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
            qkv = select_set(qkv, self.num_options, option)
        # Batched over (sample, head); logits laid out [key, query] so that the softmax
        # runs over a non-last dim (several times faster on CPU than a last dim of size K).
        q, key, val = attention_layout(qkv, (heads, dk, dv))
        attn = torch.softmax(torch.bmm(key, q), dim=1)  # [B*nh, K key, K query]; q is pre-scaled
        read = torch.bmm(val, attn).permute(2, 0, 1).reshape(k, batch, heads * dv)
        update = torch.baddbmm(b_out, read, w_out)
        if self.sep_comm:
            update = select_set(update, self.num_options, option)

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
            if self.selection != "top_k":
                parts.append(f"selection={self.selection!r}")
            if self.mechanism_inputs != "whole":
                parts.append(f"mechanism_inputs={self.mechanism_inputs!r}")
            if self.num_tokens is not None:
                parts.append(f"num_tokens={self.num_tokens}")
            parts += [f"{n}=True" for n in ("joint_p", "sep_v", "sep_comm") if getattr(self, n)]
        return ", ".join(parts)
