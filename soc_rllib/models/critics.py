"""SOC's recurrent critics: twin inter-option and twin intra-option Q, computed together.

The twin inter-option critics Q_psi1, Q_psi2 (s) -> R^|Omega| and the twin
intra-option critics Q_phi1, Q_phi2 (s, omega) -> R^|A| (discrete) or
(s, omega, a) -> R (continuous) read the full state through a trunk (an
observation encoder and an LSTM). Twin i of the inter-option critic and twin i
of the intra-option critic share trunk i, with a head each; the two twins share
nothing, so the min over twins keeps its bias correction. One trunk per twin
instead of one per critic halves the critics' cost (the MiniGrid CNN dominates
an update). Both trunks' LSTMs are members of one ``GroupLSTMCell``: one op per
step for both.

Plain PyTorch: nothing here knows of RLlib.
"""

from __future__ import annotations

import gymnasium as gym
import torch
from torch import nn

from soc_rllib.models.encoders import make_encoder
from soc_rllib.models.layers import GroupLinear, GroupLSTMCell

NUM_TWINS = 2  # trunk i serves Q_psi_i and Q_phi_i


class RecurrentCriticEnsemble(nn.Module):
    """Twin inter-option and twin intra-option Q networks on two LSTM trunks (one per twin)."""

    def __init__(
        self,
        observation_space: gym.Space,
        action_space: gym.Space,
        num_options: int,
        hidden_size: int,
        fused_lstm: bool = False,
    ) -> None:
        super().__init__()
        self.num_options = num_options
        self.hidden_size = hidden_size
        self.discrete = isinstance(action_space, gym.spaces.Discrete)
        self.encoder = make_encoder(observation_space, hidden_size, members=NUM_TWINS)
        self.lstm = GroupLSTMCell(NUM_TWINS, self.encoder.output_size, hidden_size, fused=fused_lstm)
        self.inter_head = GroupLinear(2, hidden_size, num_options)
        if self.discrete:
            self.num_actions = int(action_space.n)
            self.intra_head = GroupLinear(2, hidden_size, num_options * self.num_actions)
        else:
            action_size = int(action_space.shape[0])
            self.intra_hidden = GroupLinear(2, hidden_size + action_size, hidden_size)
            self.intra_out = GroupLinear(2, hidden_size, num_options)

    def initial_state(self) -> dict[str, torch.Tensor]:
        """Zero ``(h, c)`` without a batch axis: ``[twins, H]`` each."""
        zeros = self.lstm.bias.new_zeros(NUM_TWINS, self.hidden_size)
        return {"h": zeros, "c": zeros.clone()}

    def unroll(self, obs: torch.Tensor, state: dict[str, torch.Tensor]) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        """Run both trunks over ``obs [N, T, ...]`` from ``state`` (``[N, twins, H]`` each).

        Returns the hidden states ``[twins, N, T, H]`` and the final state.
        """
        n, t = obs.shape[:2]
        features = self.encoder(obs.reshape(n * t, *obs.shape[2:]))  # [N*T, M, F]
        twin_major = features.view(n, t, NUM_TWINS, -1).permute(2, 0, 1, 3)  # [M, N, T, F]
        hidden, (h, c) = self.lstm.unroll(twin_major, (state["h"], state["c"]))
        return hidden, {"h": h, "c": c}

    def inter_q(self, hidden: torch.Tensor) -> torch.Tensor:
        """Q_psi1, Q_psi2: ``[twins, *B, H]`` -> ``[2, *B, |Omega|]``."""
        return self._group_major(self.inter_head, hidden)

    def intra_q_discrete(self, hidden: torch.Tensor) -> torch.Tensor:
        """Q_phi1, Q_phi2 for every option and action: ``[2, *B, |Omega|, |A|]``."""
        q = self._group_major(self.intra_head, hidden)
        return q.unflatten(-1, (self.num_options, self.num_actions))

    def intra_q_continuous(self, hidden: torch.Tensor, actions: torch.Tensor, frozen: bool = False) -> torch.Tensor:
        """Q_phi1, Q_phi2 (s, omega, a) for every option: ``[2, *B, |Omega|]``.

        ``frozen=True`` evaluates with detached weights and trunk, so a policy loss
        (eq. 3.17) sends gradient into the action only, never into the critics.
        """
        phi = hidden.detach() if frozen else hidden
        inputs = torch.cat([phi, actions.unsqueeze(0).expand(2, *actions.shape)], dim=-1)
        layer_1 = torch.relu(self._group_major(self.intra_hidden, inputs, frozen))
        return self._group_major(self.intra_out, layer_1, frozen)

    @staticmethod
    def _group_major(layer: GroupLinear, x: torch.Tensor, frozen: bool = False) -> torch.Tensor:
        """Apply ``layer`` to group-major ``[G, *B, in]`` -> ``[G, *B, out]`` (detached weights if frozen)."""
        weight, bias = layer.weight, layer.bias
        if frozen:
            weight, bias = weight.detach(), bias.detach()
        groups, lead = x.shape[0], x.shape[1:-1]
        y = torch.baddbmm(bias.unsqueeze(1), x.reshape(groups, -1, x.shape[-1]), weight)
        return y.view(groups, *lead, -1)
