"""Observation encoders: shapes, member independence, the fast pooling path and the encoding of repeated images."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch

from soc_rllib.models import encoders
from soc_rllib.models.encoders import MiniGridCNN, make_encoder, max_pool_2x2, unique_rows

IMAGE = gym.spaces.Box(0, 255, (7, 7, 3), np.uint8)


@pytest.mark.parametrize("shape", [(5, 16, 6, 6), (2, 3, 7, 5)])
def test_fast_pooling_equals_max_pool2d_without_gradient(shape):
    x = torch.randn(shape)
    with torch.no_grad():
        assert torch.equal(max_pool_2x2(x), torch.nn.functional.max_pool2d(x, 2))


def test_pooling_with_gradient_routes_it_to_the_maxima():
    x = torch.randn(3, 4, 6, 6, requires_grad=True)
    max_pool_2x2(x).sum().backward()
    assert x.grad.sum() == 3 * 4 * 9  # one window maximum each receives gradient 1
    assert set(x.grad.unique().tolist()) == {0.0, 1.0}


def plain_layer_stack(cnn: MiniGridCNN) -> torch.nn.Sequential:
    """The textbook form of the same network, sharing ``cnn``'s weights."""
    relu = torch.nn.ReLU()
    return torch.nn.Sequential(
        cnn.conv1, relu, torch.nn.MaxPool2d(2), cnn.conv2, relu, cnn.conv3, relu, torch.nn.Flatten()
    )


@pytest.mark.parametrize("size", [7, 9])  # 7: the last conv runs as a matmul; 9: as a convolution
def test_cnn_rewrites_equal_the_plain_layer_stack_in_value_and_gradient(size):
    cnn = MiniGridCNN(3).to(memory_format=torch.channels_last)
    images = torch.randint(0, 10, (6, 3, size, size)).float().contiguous(memory_format=torch.channels_last)
    fast = cnn(images)
    fast_grads = torch.autograd.grad(fast.square().sum(), list(cnn.parameters()))
    plain = plain_layer_stack(cnn)(images)
    plain_grads = torch.autograd.grad(plain.square().sum(), list(cnn.parameters()))
    assert fast.shape == plain.shape == (6, 64 if size == 7 else 64 * 4)
    torch.testing.assert_close(fast, plain)
    for fast_grad, plain_grad in zip(fast_grads, plain_grads):
        torch.testing.assert_close(fast_grad, plain_grad)
    with torch.no_grad():
        torch.testing.assert_close(cnn(images), plain)


def test_image_encoder_gives_each_member_its_own_features():
    encoder = make_encoder(IMAGE, hidden_size=32, members=2)
    obs = torch.randint(0, 10, (4, 7, 7, 3), dtype=torch.uint8)
    features = encoder(obs)
    assert features.shape == (4, 2, encoder.output_size) and encoder.output_size == 64
    assert not torch.allclose(features[:, 0], features[:, 1])
    features[:, 0].sum().backward()
    assert encoder.members[0].conv1.weight.grad.abs().sum() > 0
    other = encoder.members[1].conv1.weight.grad
    assert other is None or not other.any(), "member 0's output must not depend on member 1's weights"


def test_vector_encoder_shapes_and_bad_space():
    encoder = make_encoder(gym.spaces.Box(-1, 1, (10,), np.float32), hidden_size=16, members=2)
    assert encoder(torch.randn(3, 10)).shape == (3, 2, 16)
    with pytest.raises(ValueError, match="not supported"):
        make_encoder(gym.spaces.Discrete(3), hidden_size=16)


def rows_with_repeats(generator: torch.Generator, count: int = 24) -> torch.Tensor:
    """``count`` MiniGrid-like images drawn from 5 distinct ones, in a shuffled order."""
    distinct = torch.randint(0, 11, (5, 7, 7, 3), dtype=torch.uint8, generator=generator)
    return distinct[torch.randint(0, 5, (count,), generator=generator)]


def test_unique_rows_finds_each_distinct_row_once_and_rebuilds_the_input():
    obs = rows_with_repeats(torch.Generator().manual_seed(0))
    distinct, inverse = unique_rows(obs)
    assert distinct.shape[0] == len({tuple(row.flatten().tolist()) for row in obs})
    assert len({tuple(row.flatten().tolist()) for row in distinct}) == distinct.shape[0]
    assert torch.equal(distinct[inverse], obs)


def test_unique_rows_is_exact_when_every_hash_collides(monkeypatch):
    monkeypatch.setattr(encoders, "_hash_multipliers", lambda width, device: torch.zeros(width, dtype=torch.int64))
    obs = rows_with_repeats(torch.Generator().manual_seed(1))
    distinct, inverse = unique_rows(obs)  # every key is 0: the check must catch it
    assert distinct.shape[0] == len({tuple(row.flatten().tolist()) for row in obs})
    assert torch.equal(distinct[inverse], obs)


def test_unique_rows_compares_float_rows_bitwise():
    rows = torch.tensor([[0.0, 1.0], [-0.0, 1.0], [0.0, 1.0]])
    distinct, inverse = unique_rows(rows)
    assert distinct.shape[0] == 2 and inverse[0] == inverse[2] != inverse[1]
    assert torch.equal(distinct[inverse].view(torch.int32), rows.view(torch.int32))


def test_image_encoder_on_repeated_images_equals_one_image_at_a_time_in_value_and_gradient():
    """Each distinct image is encoded once; values and weight gradients match encoding every image alone."""
    encoder = make_encoder(IMAGE, hidden_size=32, members=2)
    obs = rows_with_repeats(torch.Generator().manual_seed(2), count=encoders.DEDUPLICATE_FROM_IMAGES)
    weights = torch.randn(obs.shape[0], 2, encoder.output_size)  # a different weight for every occurrence
    parameters = list(encoder.parameters())
    features = encoder(obs)
    grads = torch.autograd.grad((features * weights).sum(), parameters)
    one_by_one = torch.cat([encoder(image.unsqueeze(0)) for image in obs])
    grads_one_by_one = torch.autograd.grad((one_by_one * weights).sum(), parameters)
    torch.testing.assert_close(features, one_by_one)
    for grad, expected in zip(grads, grads_one_by_one, strict=True):
        # The same float32 sum over 128 occurrences, added in another order.
        torch.testing.assert_close(grad, expected, rtol=1e-4, atol=1e-4)
