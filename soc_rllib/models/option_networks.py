"""The intra-option policies and terminations of SOC and OC.

``OptionPolicy`` encodes the observation, runs a recurrent core and ends in a
separate linear head per option. SOC's core is the option-attention RIM cell
(only the option's top-k mechanisms update); OC's core is a single LSTM over
the full state. ``TerminationNetwork`` gives beta(s, omega) for every option:
SOC feeds each option its factored state, OC the full encoded state.

Plain PyTorch: nothing here knows of RLlib.
"""

from __future__ import annotations

import gymnasium as gym
import torch
from torch import nn

from soc_rllib.models.encoders import make_encoder
from soc_rllib.models.layers import GroupLinear, GroupLSTMCell
from soc_rllib.models.rim import RIMCell
from soc_rllib.models.tokens import make_tokenizer


class OptionPolicy(nn.Module):
    """pi(a | s, omega): encoder -> recurrent core -> per-option head.

    Discrete actions: the head gives logits ``[*, |A|]``. Continuous: the mean
    and log-std of a Gaussian ``[*, 2 |A|]``, squashed by the caller.
    """

    def __init__(
        self,
        observation_space: gym.Space,
        action_space: gym.Space,
        num_options: int,
        state_abstraction: bool,
        num_mechanisms: int,
        top_k: int,
        mechanism_hidden_size: int,
        value_size: int,
        encoder_hidden_size: int,
        comm_num_heads: int,
        comm_key_size: int,
        sharing: tuple[str, ...] = (),
        mechanism_selection: str = "top_k",
        mechanism_inputs: str = "whole",
        token_size: int | None = None,
        token_groups: tuple[tuple[int, ...], ...] | None = None,
        fused_lstm: bool = False,
    ) -> None:
        super().__init__()
        self.num_options = num_options
        self.state_abstraction = state_abstraction
        tokens = state_abstraction and mechanism_inputs == "tokens"
        self.reads_tokens = tokens
        if tokens:
            # The mechanisms attend to the observation's parts themselves: no encoder mixes them first.
            self.encoder = make_tokenizer(observation_space, token_size, token_groups)
        else:
            self.encoder = make_encoder(observation_space, encoder_hidden_size, members=1)
        features = self.encoder.output_size
        if state_abstraction:
            self.core = RIMCell(
                features,
                hidden_size=mechanism_hidden_size,
                num_mechanisms=num_mechanisms,
                top_k=top_k,
                selector="option",
                num_options=num_options,
                value_size=value_size,
                joint_p="JointP" in sharing,
                sep_v="SepV" in sharing,
                sep_comm="SepComm" in sharing,
                selection=mechanism_selection,
                mechanism_inputs=mechanism_inputs,
                num_tokens=self.encoder.num_tokens if tokens else None,
                comm_num_heads=comm_num_heads,
                comm_key_size=comm_key_size,
            )
            core_output = self.core.output_size
        else:
            # OC: one LSTM as large as SOC's K mechanisms together, over the full state.
            core_output = num_mechanisms * mechanism_hidden_size
            self.core = GroupLSTMCell(1, features, core_output, fused=fused_lstm)
        if isinstance(action_space, gym.spaces.Discrete):
            head_size = int(action_space.n)
        else:
            head_size = 2 * int(action_space.shape[0])
        self.heads = GroupLinear(num_options, core_output, head_size)

    @property
    def termination_input_size(self) -> int:
        return self.core.factored_state_size if self.state_abstraction else self.encoder.output_size

    def initial_state(self) -> dict[str, torch.Tensor]:
        """Zero ``(h, c)`` without a batch axis: ``[K, H]`` (SOC) or ``[1, H]`` (OC)."""
        h, c = self.core.initial_state(1)
        return {"h": h[0], "c": c[0]}

    def encode(self, obs: torch.Tensor) -> torch.Tensor:
        """``[N, *obs_shape]`` -> ``[N, F]`` (tokens: ``[N, J*D]``, flattened)."""
        features = self.encoder(obs)
        return features if self.reads_tokens else features[:, 0]

    def termination_input(self, features: torch.Tensor, options: torch.Tensor) -> torch.Tensor:
        """What beta reads for ``options [*]`` (-1: none yet), with no gradient into the policy.

        SOC: the option's factored state (top-k scores times W^V x), ``[*, K*V]``.
        OC: the full encoded state, ``[*, F]``.
        """
        with torch.no_grad():
            if not self.state_abstraction:
                return features.detach()
            return self.core.factored_state_of(features, options.clamp(min=0).long())

    def unroll(
        self, features: torch.Tensor, options: torch.Tensor, state: dict[str, torch.Tensor]
    ) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        """Run the core over ``features [N, T, F]`` with the option of each step ``[N, T]``.

        Returns the head outputs of each step's option ``[N, T, head]`` and the final state.
        """
        per_option, state = self.unroll_every_head(features, options, state)
        index = options.long()[..., None, None].expand(*options.shape, 1, per_option.shape[-1])
        return per_option.gather(-2, index).squeeze(-2), state

    def unroll_every_head(
        self, features: torch.Tensor, options: torch.Tensor, state: dict[str, torch.Tensor]
    ) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        """As :meth:`unroll`, with every option's head on the core's output ``[N, T, O, head]``.

        OC's core reads no option, so each head is exactly that option's policy at the step. SOC's core
        updates the mechanisms of the option in use, so another option's head reads a state its own
        mechanisms would not have made: an approximation of its policy there.
        """
        h, c = state["h"], state["c"]
        if self.state_abstraction:
            core_out, (h, c), _ = self.core(features, (h, c), options)
        else:
            hidden, (h, c) = self.core.unroll(features.unsqueeze(0), (h, c))
            core_out = hidden[0]
        return self.heads.forward_shared(core_out), {"h": h, "c": c}


class TerminationNetwork(nn.Module):
    """beta(s, omega) for every option: an LSTM over what beta reads, a sigmoid head per option.

    At step t beta reads the input for the option in use before t (SOC: that
    option's factored state; OC: the full encoded state) and judges whether that
    option ends in s_t. Recurrent like the thesis's other networks; its state
    lives in the module state with the others. Output ``[N, T, O]``.
    """

    def __init__(
        self,
        input_size: int,
        num_options: int,
        hidden_size: int,
        bias_init: float | None = None,
        fused_lstm: bool = False,
    ) -> None:
        super().__init__()
        self.hidden_size = hidden_size
        self.lstm = GroupLSTMCell(1, input_size, hidden_size, fused=fused_lstm)
        self.heads = GroupLinear(num_options, hidden_size, 1)
        if bias_init is not None:  # beta starts near sigmoid(bias_init) instead of near 0.5
            with torch.no_grad():
                self.heads.bias.fill_(bias_init)

    def initial_state(self) -> dict[str, torch.Tensor]:
        h, c = self.lstm.initial_state(1)
        return {"h": h[0], "c": c[0]}

    def unroll(
        self, inputs: torch.Tensor, state: dict[str, torch.Tensor]
    ) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        """``inputs [N, T, F]`` from ``state`` (``[N, 1, H]`` each) -> beta ``[N, T, O]`` and the final state."""
        hidden, (h, c) = self.lstm.unroll(inputs.unsqueeze(0), (state["h"], state["c"]))
        logits = self.heads.forward_shared(hidden[0])  # [N, T, O, 1]
        return torch.sigmoid(logits).squeeze(-1), {"h": h, "c": c}
