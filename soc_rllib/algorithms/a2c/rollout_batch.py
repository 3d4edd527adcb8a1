"""Learner connector: on-policy episode chunks -> one padded row per chunk.

A2C's advantages run backwards through each chunk from the value of the
observation after its last step. Keeping every chunk in one row, padded to the
longest chunk of the batch, makes that recursion exact with no stitching of
rows, and gives the recurrent core one unroll from the state the EnvRunner had
before the chunk's first step. RLlib's default learner pipeline instead cuts
episodes into rows of a fixed ``max_seq_len``; no fixed length is safe here,
because an EnvRunner with several envs hands out chunks longer than
``rollout_fragment_length`` (its reset steps do not count as timesteps).

Each row holds the chunk's ``L + 1`` observations (the last one is the
bootstrap state, so one unroll yields every value), its ``L`` actions and
rewards, ``terminated`` on the last step of a chunk whose episode terminated,
and the loss mask of the valid steps.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from ray.rllib.connectors.connector_v2 import ConnectorV2
from ray.rllib.core import DEFAULT_MODULE_ID
from ray.rllib.core.columns import Columns
from ray.rllib.utils.annotations import override
from ray.rllib.utils.numpy import convert_to_numpy


def pad_rows(rows: list[np.ndarray], length: int) -> np.ndarray:
    """Stack arrays ``[L_i, ...]`` (``L_i <= length``) into ``[N, length, ...]``, zeros after each.

    One scatter of the concatenated rows, not a copy per row.
    """
    lengths = np.array([len(row) for row in rows])
    flat = np.concatenate(rows)
    row_index = np.repeat(np.arange(len(rows)), lengths)
    column_index = np.arange(len(flat)) - np.repeat(np.cumsum(lengths) - lengths, lengths)
    out = np.zeros((len(rows), length, *flat.shape[1:]), dtype=flat.dtype)
    out[row_index, column_index] = flat
    return out


class A2CRolloutBatcher(ConnectorV2):
    """Turns sampled episode chunks into the padded rollout batch of A2C's Learner."""

    def __init__(self, input_observation_space=None, input_action_space=None, *, device=None, **kwargs) -> None:
        super().__init__(input_observation_space, input_action_space, **kwargs)
        self.device = device

    @override(ConnectorV2)
    def __call__(self, *, rl_module, batch: dict[str, Any], episodes: list, **kwargs) -> dict[str, Any]:
        module = rl_module[DEFAULT_MODULE_ID]
        initial_state = convert_to_numpy(module.get_initial_state())
        chunks = [chunk for chunk in episodes if len(chunk)]
        lengths = np.array([len(chunk) for chunk in chunks])
        steps = int(lengths.max())

        # A chunk that starts its episode starts from the exact initial state; any
        # other from the state the EnvRunner stored on the step before it.
        states = [
            initial_state
            if chunk.t_started == 0
            else chunk.get_extra_model_outputs(Columns.STATE_OUT, indices=-1, neg_index_as_lookback=True)
            for chunk in chunks
        ]
        terminated = np.zeros((len(chunks), steps), dtype=bool)
        terminated[np.arange(len(chunks)), lengths - 1] = [chunk.is_terminated for chunk in chunks]
        module_batch = {
            Columns.OBS: pad_rows([np.asarray(c.get_observations(slice(0, len(c) + 1))) for c in chunks], steps + 1),
            Columns.ACTIONS: pad_rows([np.asarray(c.get_actions()) for c in chunks], steps),
            Columns.REWARDS: pad_rows([np.asarray(c.get_rewards(), dtype=np.float32) for c in chunks], steps),
            Columns.TERMINATEDS: terminated,
            Columns.LOSS_MASK: np.arange(steps)[None, :] < lengths[:, None],
            Columns.SEQ_LENS: lengths.astype(np.int32),
            Columns.STATE_IN: {key: np.stack([np.asarray(s[key]) for s in states]) for key in initial_state},
        }

        def to_tensor(array: np.ndarray) -> torch.Tensor:
            return torch.from_numpy(np.ascontiguousarray(array)).to(self.device or "cpu")

        batch[DEFAULT_MODULE_ID] = {
            key: {k: to_tensor(v) for k, v in value.items()} if isinstance(value, dict) else to_tensor(value)
            for key, value in module_batch.items()
        }
        return batch
