"""Connector pieces that let the algorithms read any env's observations as they are.

MiniGrid observations stay ``uint8`` in the env and the replay buffer (a
quarter of the memory of float32); RLlib's default encoders expect floats.
``CastObservationsToFloat`` casts the tensors at the very end of a pipeline,
after batching, so episodes and buffers keep the compact dtype.

The networks take a flat vector Box or a ``uint8`` image Box. Any other observation
(Discrete, MultiDiscrete, MultiBinary, Dict, Tuple, a Box of another rank) is
flattened by RLlib's own ``FlattenObservations`` as the first env-to-module piece
(``FlattenObservationsMixin``): one-hot for the discrete parts, concatenated in
the space's order. It writes the flat observation back into the episode, so the
replay buffer and the Learner see it too, and the module is built for the flat Box.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import torch
from ray.rllib.connectors.common.flatten_observations import FlattenObservations
from ray.rllib.connectors.connector_v2 import ConnectorV2
from ray.rllib.core.columns import Columns
from ray.rllib.utils.numpy import flatten_inputs_to_1d_tensor
from ray.rllib.utils.spaces.space_utils import get_base_struct_from_space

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


def takes_as_is(space: gym.Space) -> bool:
    """A flat vector Box or a ``uint8`` image Box: what the networks read without flattening."""
    if not isinstance(space, gym.spaces.Box):
        return False
    return len(space.shape) == 1 or (len(space.shape) == 3 and space.dtype == np.uint8)


def flattens(space: gym.Space) -> bool:
    """Whether RLlib's ``FlattenObservations`` turns ``space`` into a flat Box (Box, the discrete spaces,
    and Dict and Tuple of them); Text, Graph and Sequence spaces do not flatten."""
    if isinstance(space, gym.spaces.Dict):
        return all(flattens(sub) for sub in space.spaces.values())
    if isinstance(space, gym.spaces.Tuple):
        return all(flattens(sub) for sub in space.spaces)
    return isinstance(space, (gym.spaces.Box, gym.spaces.Discrete, gym.spaces.MultiDiscrete, gym.spaces.MultiBinary))


class FlattenObservationsMixin:
    """Mix into an ``AlgorithmConfig`` subclass: flatten observations the networks cannot read as they are.

    A pipeline that already holds a ``FlattenObservations`` (the user's ``env_to_module_connector``) is left alone.
    """

    def build_env_to_module_connector(self, *args, **kwargs):
        pipeline = super().build_env_to_module_connector(*args, **kwargs)
        space = pipeline.input_observation_space
        flattened = any(isinstance(piece, FlattenObservations) for piece in pipeline.connectors)
        if space is not None and not takes_as_is(space) and not flattened:
            pipeline.prepend(FlattenObservations())
        return pipeline


class FlattenedObservations(gym.ObservationWrapper):
    """An env whose observations are flattened as ``FlattenObservations`` flattens them for the module.

    For running a trained module outside RLlib's EnvRunners (``soc-rllib analyze``): the same space (the
    connector's own) and the same function (RLlib's ``flatten_inputs_to_1d_tensor``), so the module sees what
    it was trained on.
    """

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        connector = FlattenObservations(
            input_observation_space=env.observation_space, input_action_space=env.action_space
        )
        self.observation_space = connector.observation_space
        self._structure = get_base_struct_from_space(env.observation_space)

    def observation(self, observation):
        flat = flatten_inputs_to_1d_tensor(observation, spaces_struct=self._structure, batch_axis=False)
        return np.asarray(flat, dtype=np.float32)
