"""Observation encoders for several independent networks at once.

SOC runs four critics (twin inter-option and twin intra-option Q) on the same
observation. Each keeps its own weights; the encoder of all members takes the
observation once. Input ``[N, *obs_shape]`` -> output ``[N, members, features]``.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import torch
from torch import nn

from soc_rllib.models.layers import GroupLinear

# MiniGrid's 7x7 view: 2x2 convolutions and one 2x2 pooling reduce it to 1x1x64
# (the architecture used for MiniGrid in the thesis's A2C/RIM code base).
IMAGE_CHANNELS = (16, 32, 64)


def max_pool_2x2(x: torch.Tensor) -> torch.Tensor:
    """2x2 max pooling (stride 2, floor), fast when no gradient is needed.

    Target critics and acting need no gradient; there the max of four strided
    views is several times faster than ``max_pool2d``, which also computes the
    argmax indices its backward needs. With gradients, ``max_pool2d`` is the
    faster of the two (timings: ``benchmarks/results/design_choices.md``).
    """
    if torch.is_grad_enabled() and x.requires_grad:
        return nn.functional.max_pool2d(x, 2)
    height, width = x.shape[-2] // 2 * 2, x.shape[-1] // 2 * 2
    x = x[..., :height, :width]
    rows = torch.maximum(x[..., 0::2, :], x[..., 1::2, :])
    return torch.maximum(rows[..., 0::2], rows[..., 1::2])


class MiniGridCNN(nn.Module):
    """conv 2x2 -> ReLU -> max-pool 2x2 -> conv 2x2 -> ReLU -> conv 2x2 -> ReLU, flattened.

    Two exact rewrites make it cheaper than the plain layer stack
    (``benchmarks/results/design_choices.md``):

    * the ReLU runs after the pooling, on a quarter of the values: max and ReLU
      commute, both being monotone;
    * a last convolution whose kernel covers its whole input (MiniGrid's 7x7 view
      leaves 2x2) is a linear map of the flattened input, and one matmul is
      faster than oneDNN's convolution at that size.

    Expects channels-last float images ``[N, C, H, W]``.
    """

    def __init__(self, channels: int) -> None:
        super().__init__()
        c1, c2, c3 = IMAGE_CHANNELS
        self.conv1 = nn.Conv2d(channels, c1, 2)
        self.conv2 = nn.Conv2d(c1, c2, 2)
        self.conv3 = nn.Conv2d(c2, c3, 2)

    def forward(self, images: torch.Tensor) -> torch.Tensor:
        # In place: neither a pooling's nor a convolution's backward needs its output.
        hidden = max_pool_2x2(self.conv1(images)).relu_()
        hidden = self.conv2(hidden).relu_()
        if tuple(hidden.shape[-2:]) != self.conv3.kernel_size:
            return self.conv3(hidden).relu_().flatten(1)
        # Flattened in (h, w, c) order on both sides; for channels-last tensors both are views.
        flat = hidden.permute(0, 2, 3, 1).reshape(hidden.shape[0], -1)
        weight = self.conv3.weight.permute(0, 2, 3, 1).reshape(self.conv3.out_channels, -1)
        return nn.functional.linear(flat, weight, self.conv3.bias).relu_()


def unique_rows(x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """The distinct rows of ``x [N, *]`` (bitwise) and, per row, the index of its distinct row.

    ``x[inverse]`` rebuilds ``x``. Rows are grouped by a 64-bit hash of their bytes
    (one sort of N keys) and every row is then compared with its group's first row,
    so the result is exact whatever the hash does: a collision falls back to
    ``torch.unique(dim=0)``, a lexicographic sort of whole rows, several times slower.
    The order of the distinct rows is unspecified.
    """
    n = x.shape[0]
    rows = x.reshape(n, -1).contiguous().view(torch.uint8)
    words = nn.functional.pad(rows, (0, -rows.shape[1] % 8)).view(torch.int64)  # 8 bytes per word
    keys = (words * _hash_multipliers(words.shape[1], x.device)).sum(dim=1)  # int64 products wrap around
    _, inverse = torch.unique(keys, return_inverse=True)
    first = _first_occurrences(inverse)
    if not torch.equal(words[first][inverse], words):
        _, inverse = torch.unique(words, dim=0, return_inverse=True)
        first = _first_occurrences(inverse)
    return x[first], inverse


def _first_occurrences(inverse: torch.Tensor) -> torch.Tensor:
    """For each group of ``inverse`` (labels 0..G-1), the index of its first row."""
    n = inverse.shape[0]
    groups = int(inverse.max()) + 1 if n else 0
    first = torch.full((groups,), n, dtype=torch.int64, device=inverse.device)
    return first.scatter_reduce_(0, inverse, torch.arange(n, device=inverse.device), reduce="amin")


_HASH_MULTIPLIERS: dict[tuple[int, torch.device], torch.Tensor] = {}


def _hash_multipliers(width: int, device: torch.device) -> torch.Tensor:
    """Fixed odd 64-bit multipliers, one per word (seeded by the width: no draw from the global RNG)."""
    key = (width, device)
    if key not in _HASH_MULTIPLIERS:
        generator = torch.Generator().manual_seed(width)
        odd = torch.randint(-(2**62), 2**62, (width,), generator=generator, dtype=torch.int64, device="cpu") * 2 + 1
        _HASH_MULTIPLIERS[key] = odd.to(device)
    return _HASH_MULTIPLIERS[key]


def is_image_space(space: gym.Space) -> bool:
    return isinstance(space, gym.spaces.Box) and len(space.shape) == 3


DEDUPLICATE_FROM_IMAGES = 128
"""Batches of fewer images (acting: one per env) skip the search for repeats, which costs more there than
it saves (``benchmarks/results/design_choices.md``)."""


class GroupedImageEncoder(nn.Module):
    """``members`` independent MiniGrid CNNs over ``[N, H, W, C]`` images (any dtype).

    Separate convolutions per member are faster on CPU than one grouped
    convolution (``benchmarks/results/design_choices.md``), so the members keep
    their own layers and share only the input cast.

    In a batch of at least ``DEDUPLICATE_FROM_IMAGES`` images, each distinct image
    goes through the CNNs once and its features are copied to every place it occurs:
    a replayed MiniGrid batch repeats its images many times over (about one in ten
    of DoorKey's 1,344 is distinct), and the copy's backward sums the duplicates'
    gradients, as the convolutions' weight gradients would.
    """

    def __init__(self, observation_space: gym.spaces.Box, members: int = 1) -> None:
        super().__init__()
        height, width, channels = observation_space.shape
        # Channels-last weights and inputs: the env's HWC images need no transpose, and
        # oneDNN's convolutions are faster in that layout (benchmarks/results/design_choices.md).
        self.members = nn.ModuleList(MiniGridCNN(channels) for _ in range(members)).to(
            memory_format=torch.channels_last
        )
        with torch.no_grad():
            sample = torch.zeros(1, channels, height, width).contiguous(memory_format=torch.channels_last)
            self.output_size = self.members[0](sample).shape[-1]

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        if obs.shape[0] < DEDUPLICATE_FROM_IMAGES:
            return self._encode(obs)
        distinct, inverse = unique_rows(obs)
        return self._encode(distinct)[inverse]

    def _encode(self, obs: torch.Tensor) -> torch.Tensor:
        # uint8 HWC from the env -> float NCHW in channels-last layout (the same memory order).
        images = obs.permute(0, 3, 1, 2).float().contiguous(memory_format=torch.channels_last)
        return torch.stack([member(images) for member in self.members], dim=1)


class GroupedVectorEncoder(nn.Module):
    """``members`` independent two-layer MLPs over flat vector observations."""

    def __init__(self, observation_space: gym.spaces.Box, hidden_size: int, members: int = 1) -> None:
        super().__init__()
        self.first = GroupLinear(members, int(np.prod(observation_space.shape)), hidden_size)
        self.second = GroupLinear(members, hidden_size, hidden_size)
        self.output_size = hidden_size

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        hidden = torch.relu(self.first.forward_shared(obs.flatten(1).float()))
        return torch.relu(self.second(hidden))


def make_encoder(observation_space: gym.Space, hidden_size: int, members: int = 1) -> nn.Module:
    """The encoder for ``observation_space``: a CNN for images, an MLP for vectors."""
    if is_image_space(observation_space):
        return GroupedImageEncoder(observation_space, members)
    if isinstance(observation_space, gym.spaces.Box) and len(observation_space.shape) == 1:
        return GroupedVectorEncoder(observation_space, hidden_size, members)
    raise ValueError(
        f"observation space {observation_space} is not supported: use an image Box (H, W, C) or a flat vector Box (n,)"
    )
