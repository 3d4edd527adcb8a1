"""Connector pieces that let RLlib's built-in algorithms read the thesis envs as they are.

MiniGrid observations stay ``uint8`` in the env and the replay buffer (a
quarter of the memory of float32); RLlib's default encoders expect floats.
``CastObservationsToFloat`` casts the tensors at the very end of a pipeline,
after batching, so episodes and buffers keep the compact dtype.
"""

from __future__ import annotations

from typing import Any

import torch
from ray.rllib.connectors.connector_v2 import ConnectorV2
from ray.rllib.core.columns import Columns

OBSERVATION_COLUMNS = (Columns.OBS, Columns.NEXT_OBS)


class CastObservationsToFloat(ConnectorV2):
    """Cast the observation columns of an already-tensorised batch to float32."""

    def __call__(self, *, batch: dict[str, Any], **kwargs) -> dict[str, Any]:
        # Single-agent env-to-module batches are flat; learner batches are keyed by module.
        module_batches = [batch] if Columns.OBS in batch else [b for b in batch.values() if isinstance(b, dict)]
        for module_batch in module_batches:
            for column in OBSERVATION_COLUMNS:
                value = module_batch.get(column)
                if isinstance(value, torch.Tensor) and not value.is_floating_point():
                    module_batch[column] = value.float()
        return batch


class FloatObservationsMixin:
    """Mix into an RLlib ``AlgorithmConfig`` subclass: append the cast to both pipelines."""

    def build_env_to_module_connector(self, *args, **kwargs):
        pipeline = super().build_env_to_module_connector(*args, **kwargs)
        pipeline.append(CastObservationsToFloat())
        return pipeline

    def build_learner_connector(self, *args, **kwargs):
        pipeline = super().build_learner_connector(*args, **kwargs)
        pipeline.append(CastObservationsToFloat())
        return pipeline
