"""Learner connector: replayed episode chunks -> one padded ``[N, T]`` batch of sequences.

Each chunk sampled from the episode replay buffer is a slice of one episode
(at most ``sequence_length`` steps, one step of lookback). The batch holds, per
sequence, every observation including the one after the last step (the
bootstrap state: no separate NEXT_OBS pass), the stored option of each step,
the recurrent state the EnvRunner had before the first step, and a loss mask
that excludes padding and, for chunks that start mid-episode, the burn-in steps
whose only job is to refresh a stale stored state.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from ray.rllib.connectors.connector_v2 import ConnectorV2
from ray.rllib.core import DEFAULT_MODULE_ID
from ray.rllib.core.columns import Columns
from ray.rllib.utils.numpy import convert_to_numpy

OPTIONS = "options"
LOSS_MASK = "loss_mask"
SEQ_LENS = "seq_lens"


def _pad(rows: list[np.ndarray], length: int) -> np.ndarray:
    """Stack arrays of leading length <= ``length`` into ``[N, length, ...]`` with zeros after each."""
    out = np.zeros((len(rows), length, *rows[0].shape[1:]), dtype=rows[0].dtype)
    for i, row in enumerate(rows):
        out[i, : len(row)] = row
    return out


class SOCSequenceBatcher(ConnectorV2):
    """Turns replayed chunks into the padded sequence batch that SOC's Learner consumes."""

    def __init__(
        self,
        input_observation_space=None,
        input_action_space=None,
        *,
        sequence_length: int,
        burn_in_length: int,
        device=None,
        **kwargs,
    ) -> None:
        super().__init__(input_observation_space, input_action_space, **kwargs)
        self.sequence_length = sequence_length
        self.burn_in_length = burn_in_length
        self.device = device

    def __call__(self, *, rl_module, batch: dict[str, Any], episodes: list, **kwargs) -> dict[str, Any]:
        module = rl_module[DEFAULT_MODULE_ID]
        initial_state = convert_to_numpy(module.get_initial_state())
        t = self.sequence_length
        obs, actions, rewards, options, terminated, states, lengths, warm = [], [], [], [], [], [], [], []
        for chunk in episodes:
            length = len(chunk)
            if length == 0:
                continue
            obs.append(np.asarray(chunk.get_observations(slice(0, length + 1))))
            actions.append(np.asarray(chunk.get_actions()))
            rewards.append(np.asarray(chunk.get_rewards(), dtype=np.float32))
            options.append(np.asarray(chunk.get_extra_model_outputs("option")).reshape(length).astype(np.int64))
            flags = np.zeros(length, dtype=bool)
            flags[-1] = chunk.is_terminated
            terminated.append(flags)
            # A chunk that starts the episode starts from the exact initial state.
            starts_episode = chunk.t_started == 0
            states.append(
                initial_state
                if starts_episode
                else chunk.get_extra_model_outputs(Columns.STATE_OUT, indices=-1, neg_index_as_lookback=True)
            )
            lengths.append(length)
            warm.append(0 if starts_episode else self.burn_in_length)

        steps = np.arange(t)[None, :]
        lengths_array = np.asarray(lengths)
        loss_mask = (steps < lengths_array[:, None]) & (steps >= np.asarray(warm)[:, None])
        state_in = {key: np.stack([np.asarray(s[key]) for s in states]) for key in initial_state}
        module_batch = {
            Columns.OBS: _pad(obs, t + 1),
            Columns.ACTIONS: _pad(actions, t),
            Columns.REWARDS: _pad(rewards, t),
            Columns.TERMINATEDS: _pad(terminated, t),
            OPTIONS: _pad(options, t),
            LOSS_MASK: loss_mask,
            SEQ_LENS: lengths_array.astype(np.int32),
            Columns.STATE_IN: state_in,
        }
        to_tensor = lambda x: torch.from_numpy(np.ascontiguousarray(x)).to(self.device or "cpu")
        module_batch = {
            key: ({k: to_tensor(v) for k, v in value.items()} if isinstance(value, dict) else to_tensor(value))
            for key, value in module_batch.items()
        }
        batch[DEFAULT_MODULE_ID] = module_batch
        return batch
