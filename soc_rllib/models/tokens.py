"""Observations as sets of tokens, for mechanisms that attend to parts of the observation.

With ``mechanism_inputs="tokens"`` (``soc_rllib.models.rim``) each mechanism of SOC's core reads the
observation through its own attention over tokens, as the input attention of Goyal et al. (ICLR 2021,
"Recurrent Independent Mechanisms") reads its inputs. An option then sees only what its active
mechanisms attend to. The tokenizers here turn one observation into ``J`` tokens of ``D`` features:

* a MiniGrid image (``H x W x C`` of small integers): one token per cell, the sum of an embedding of each
  channel's value (object, colour, state) and of the cell's position;
* a vector Box with fixed groups of features (an env's ``token_groups``, e.g. the authors' Moving
  Bandits: agent, each goal, index, noise): one token per group, each group through its own linear map;
* any other vector Box: one token per feature (a group of one each).

Every token then passes one shared ReLU layer, so that a key can depend on a combination of a token's
parts (a yellow key, not yellow anywhere plus a key anywhere). Outputs are flattened, ``[N, J*D]``, so
that they travel through the policy like any other encoded observation; the RIM cell unflattens them.
Plain PyTorch: nothing here knows of RLlib.
"""

from __future__ import annotations

from collections.abc import Sequence

import gymnasium as gym
import numpy as np
import torch
from torch import nn

from soc_rllib.models.layers import check_positive, uniform_

__all__ = ["GroupTokenizer", "ImageCellTokenizer", "check_token_groups", "make_tokenizer"]


def check_token_groups(groups: Sequence[Sequence[int]], num_features: int) -> tuple[tuple[int, ...], ...]:
    """``groups`` as tuples of ints; a ``ValueError`` naming the fault when a group is empty, an index is out of
    ``range(num_features)``, or a feature lies in two groups."""
    if isinstance(groups, (str, bytes)) or not isinstance(groups, Sequence) or not groups:
        raise ValueError(f"token_groups must be a non-empty list of lists of feature indices, got {groups!r}")
    checked, seen = [], set()
    for number, group in enumerate(groups):
        if isinstance(group, (str, bytes)) or not isinstance(group, Sequence) or not group:
            raise ValueError(f"token_groups[{number}] must be a non-empty list of feature indices, got {group!r}")
        indices = []
        for index in group:
            if isinstance(index, bool) or not isinstance(index, (int, np.integer)) or not 0 <= index < num_features:
                raise ValueError(
                    f"token_groups[{number}] holds {index!r}, not a feature index of the {num_features} features"
                )
            if int(index) in seen:
                raise ValueError(f"feature {int(index)} is in two of token_groups (again in group {number})")
            seen.add(int(index))
            indices.append(int(index))
        checked.append(tuple(indices))
    return tuple(checked)


class ImageCellTokenizer(nn.Module):
    """One token per cell of an ``[N, H, W, C]`` integer image: channel embeddings plus a position embedding."""

    def __init__(self, observation_space: gym.spaces.Box, token_size: int) -> None:
        super().__init__()
        height, width, channels = observation_space.shape
        self.values = int(np.max(observation_space.high)) + 1  # rows per channel's table
        self.num_tokens = height * width
        self.token_size = check_positive("token_size", token_size)
        self.channel_embedding = nn.Embedding(channels * self.values, token_size)
        self.position_embedding = nn.Parameter(torch.randn(self.num_tokens, token_size))
        self.register_buffer("channel_offsets", torch.arange(channels) * self.values, persistent=False)
        self.mix = nn.Linear(token_size, token_size)

    @property
    def output_size(self) -> int:
        return self.num_tokens * self.token_size

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        cells = obs.reshape(obs.shape[0], self.num_tokens, -1).long() + self.channel_offsets  # [N, J, C]
        embedded = self.channel_embedding(cells).sum(dim=-2) + self.position_embedding  # [N, J, D]
        return torch.relu(self.mix(embedded)).flatten(1)


class GroupTokenizer(nn.Module):
    """One token per group of features of a flat ``[N, n]`` vector, each group through its own linear map.

    Groups of unequal sizes are padded with a zero feature; a token's own weights play the part of its
    position embedding (they say which group it is).
    """

    def __init__(self, num_features: int, token_size: int, groups: Sequence[Sequence[int]] | None = None) -> None:
        super().__init__()
        groups = (
            tuple((i,) for i in range(num_features)) if groups is None else check_token_groups(groups, num_features)
        )
        self.groups = groups
        self.num_tokens = len(groups)
        self.token_size = check_positive("token_size", token_size)
        width = max(len(group) for group in groups)
        index = torch.full((self.num_tokens, width), num_features, dtype=torch.int64)  # num_features: the padding
        for number, group in enumerate(groups):
            index[number, : len(group)] = torch.tensor(group)
        self.register_buffer("feature_index", index, persistent=False)
        self.weight = nn.Parameter(torch.empty(self.num_tokens, width, token_size))
        self.bias = nn.Parameter(torch.empty(self.num_tokens, token_size))
        for number, group in enumerate(groups):  # each token's map initialised for its own group's size
            uniform_(self.weight.data[number], len(group))
            uniform_(self.bias.data[number], len(group))
        self.mix = nn.Linear(token_size, token_size)

    @property
    def output_size(self) -> int:
        return self.num_tokens * self.token_size

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        flat = obs.flatten(1).float()
        padded = nn.functional.pad(flat, (0, 1))  # the zero feature that pads short groups
        grouped = padded[:, self.feature_index]  # [N, J, width]
        embedded = torch.einsum("njg,jgd->njd", grouped, self.weight) + self.bias
        return torch.relu(self.mix(embedded)).flatten(1)


def make_tokenizer(
    observation_space: gym.Space, token_size: int, groups: Sequence[Sequence[int]] | None = None
) -> nn.Module:
    """The tokenizer for ``observation_space``: cells for an image, ``groups`` (or one per feature) for a vector."""
    if isinstance(observation_space, gym.spaces.Box) and len(observation_space.shape) == 3:
        if groups is not None:
            raise ValueError("token_groups group the features of a vector observation; an image's tokens are its cells")
        if not np.issubdtype(observation_space.dtype, np.integer):
            raise ValueError(f"image tokens embed integer cell values, got an image of {observation_space.dtype}")
        return ImageCellTokenizer(observation_space, token_size)
    if isinstance(observation_space, gym.spaces.Box) and len(observation_space.shape) == 1:
        return GroupTokenizer(int(observation_space.shape[0]), token_size, groups)
    raise ValueError(
        f"observation space {observation_space} is not supported: use an image Box (H, W, C) or a flat vector Box (n,)"
    )
