"""A2C's RLModule: encoder -> recurrent core -> actor and critic heads.

The core is chosen by ``model_config["core"]``:

* ``"lstm"`` (the thesis's A2C): one LSTM as large as the RIM's mechanisms
  together (``num_mechanisms * mechanism_hidden_size``), as for OC's policy, so
  A2C and A2C-RIM differ only in how the recurrent state is factored;
* ``"rim"`` (A2C-RIM): ``RIMCell`` with Goyal et al.'s standard selector, the
  top-k mechanisms that attend most to the input update.

Actor and critic are both recurrent: their heads read one shared core (the
usual actor-critic layout), so the two baselines differ in the core alone.
The recurrent state lives in the module state; RLlib's EnvRunners carry it
between steps and reset it at episode starts. Actions are drawn by RLlib's
default distributions from ``ACTION_DIST_INPUTS`` (categorical logits, or the
mean and log-std of a diagonal Gaussian).

The image encoder converts MiniGrid's ``uint8`` observations to float itself.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import torch
from ray.rllib.core.columns import Columns
from ray.rllib.core.rl_module.torch import TorchRLModule
from ray.rllib.utils.annotations import override
from torch import nn

from soc_rllib.algorithms.network_settings import model_setting
from soc_rllib.models.encoders import make_encoder
from soc_rllib.models.rim import RIMCell

CORES = ("lstm", "rim")
# Actions live in [-1, 1]: a standard deviation above e only saturates the clip.
LOG_STD_MIN, LOG_STD_MAX = -5.0, 1.0


class A2CTorchRLModule(TorchRLModule):
    """Actor-critic with an LSTM or RIM core; ``model_config`` comes from ``A2CConfig``."""

    @override(TorchRLModule)
    def setup(self) -> None:
        cfg = self.model_config
        if cfg["core"] not in CORES:
            raise ValueError(f"core must be one of {', '.join(CORES)}, got {cfg['core']!r}")
        if isinstance(self.action_space, gym.spaces.Discrete):
            self.continuous = False
            action_size = int(self.action_space.n)
        elif isinstance(self.action_space, gym.spaces.Box) and len(self.action_space.shape) == 1:
            self.continuous = True
            action_size = int(self.action_space.shape[0])
        else:
            raise ValueError(f"A2C supports Discrete or 1-D Box actions, got {self.action_space}")

        self.encoder = make_encoder(self.observation_space, model_setting(cfg, "encoder_hidden_size"))
        features = self.encoder.output_size
        if cfg["core"] == "rim":
            self.core = RIMCell(
                features,
                hidden_size=cfg["mechanism_hidden_size"],
                num_mechanisms=cfg["num_mechanisms"],
                top_k=cfg["top_k"],
                selector="standard",
                value_size=cfg["value_size"],
                comm_num_heads=model_setting(cfg, "comm_num_heads"),
                comm_key_size=model_setting(cfg, "comm_key_size"),
            )
            core_size = self.core.output_size
        else:
            core_size = cfg["num_mechanisms"] * cfg["mechanism_hidden_size"]
            self.core = nn.LSTM(features, core_size, batch_first=True)
        self.pi = nn.Linear(core_size, action_size)
        self.vf = nn.Linear(core_size, 1)
        if self.continuous:
            # State-independent exploration noise, the usual choice of on-policy Gaussian policies.
            self.log_std = nn.Parameter(torch.zeros(action_size))

    @override(TorchRLModule)
    def get_initial_state(self) -> dict[str, torch.Tensor]:
        """Zero ``(h, c)`` without a batch axis: ``[K, H]`` (RIM) or ``[H]`` (LSTM)."""
        if isinstance(self.core, RIMCell):
            h, c = self.core.initial_state(1)
            return {"h": h[0], "c": c[0]}
        h = self.vf.weight.new_zeros(self.core.hidden_size)
        return {"h": h, "c": h.clone()}

    def _unroll(self, batch: dict[str, Any]) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        """Run the core over ``obs [N, T, ...]`` from ``STATE_IN``; returns ``[N, T, core]`` and the final state."""
        obs = batch[Columns.OBS]
        n, steps = obs.shape[:2]
        features = self.encoder(obs.flatten(0, 1))[:, 0].unflatten(0, (n, steps))
        state = batch[Columns.STATE_IN]
        if isinstance(self.core, RIMCell):
            out, (h, c), _ = self.core(features, (state["h"], state["c"]))
            return out, {"h": h, "c": c}
        out, (h, c) = self.core(features, (state["h"].unsqueeze(0), state["c"].unsqueeze(0)))
        return out, {"h": h.squeeze(0), "c": c.squeeze(0)}

    def _action_dist_inputs(self, core_out: torch.Tensor) -> torch.Tensor:
        logits = self.pi(core_out)
        if not self.continuous:
            return logits
        log_std = self.log_std.clamp(LOG_STD_MIN, LOG_STD_MAX).expand_as(logits)
        return torch.cat([logits, log_std], dim=-1)

    @override(TorchRLModule)
    def _forward(self, batch: dict[str, Any], **kwargs) -> dict[str, Any]:
        """Acting (inference and exploration): one step per env, ``obs [N, 1, ...]``."""
        core_out, state = self._unroll(batch)
        return {Columns.ACTION_DIST_INPUTS: self._action_dist_inputs(core_out), Columns.STATE_OUT: state}

    @override(TorchRLModule)
    def _forward_train(self, batch: dict[str, Any], **kwargs) -> dict[str, Any]:
        """Training: every row's ``T + 1`` observations, the last one for the bootstrap value."""
        core_out, _ = self._unroll(batch)
        return {
            Columns.ACTION_DIST_INPUTS: self._action_dist_inputs(core_out),
            Columns.VF_PREDS: self.vf(core_out).squeeze(-1),
        }
