"""Observation encoders: shapes, member independence, and the fast pooling path."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch

from soc_rllib.models.encoders import MiniGridCNN, make_encoder, max_pool_2x2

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
