"""Observations as tokens (soc_rllib/models/tokens.py): shapes, and that each token holds only its own part."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch

from soc_rllib.envs import MovingBanditsEnv, token_groups
from soc_rllib.models.tokens import GroupTokenizer, ImageCellTokenizer, check_token_groups, make_tokenizer

IMAGE = gym.spaces.Box(0, 255, (7, 7, 3), np.uint8)


def minigrid_images(n: int, seed: int = 0) -> torch.Tensor:
    """Random cells of MiniGrid's value ranges: object < 11, colour < 6, state < 3."""
    generator = torch.Generator().manual_seed(seed)
    ranges = torch.tensor([11, 6, 3])
    return (torch.rand(n, 7, 7, 3, generator=generator) * ranges).to(torch.uint8)


def test_an_image_becomes_one_token_per_cell_and_a_token_changes_only_with_its_cell():
    torch.manual_seed(0)
    tokenizer = make_tokenizer(IMAGE, token_size=8)
    assert isinstance(tokenizer, ImageCellTokenizer)
    assert (tokenizer.num_tokens, tokenizer.output_size) == (49, 49 * 8)
    images = minigrid_images(4)
    tokens = tokenizer(images)
    assert tokens.shape == (4, 49 * 8)
    changed = images.clone()
    changed[:, 2, 5, 0] = (changed[:, 2, 5, 0] + 1) % 11  # another object in cell (2, 5)
    difference = (tokenizer(changed) - tokens).view(4, 49, 8).abs().sum(-1)
    assert (difference[:, 2 * 7 + 5] > 0).all()
    assert torch.count_nonzero(difference[:, [j for j in range(49) if j != 2 * 7 + 5]]) == 0


def test_image_tokens_know_their_position_and_each_channel_of_their_cell():
    torch.manual_seed(1)
    tokenizer = make_tokenizer(IMAGE, token_size=8)
    same = torch.zeros(1, 7, 7, 3, dtype=torch.uint8)
    same[..., 0] = 2  # a wall everywhere
    tokens = tokenizer(same).view(49, 8)
    assert not torch.equal(tokens[0], tokens[1]), "the same cell at two positions"
    for channel in range(3):
        other = same.clone()
        other[0, 0, 0, channel] += 1
        assert not torch.equal(tokenizer(other).view(49, 8)[0], tokens[0]), f"channel {channel} is read"


def test_grouped_vector_tokens_read_only_their_features_and_padding_adds_nothing():
    groups = ((0, 1), (2,), (3, 4, 5))
    tokenizer = make_tokenizer(gym.spaces.Box(-1, 1, (7,)), token_size=4, groups=groups)
    assert isinstance(tokenizer, GroupTokenizer) and tokenizer.num_tokens == 3
    obs = torch.randn(5, 7, requires_grad=True)
    tokens = tokenizer(obs).view(5, 3, 4)
    for number, group in enumerate(groups):
        (gradient,) = torch.autograd.grad(tokens[:, number].sum(), obs, retain_graph=True)
        read = (gradient.abs().sum(0) > 0).nonzero().flatten().tolist()
        assert set(read) <= set(group), f"token {number} reads {read}"
    assert torch.count_nonzero(torch.autograd.grad(tokens.sum(), obs)[0][:, 6]) == 0, "feature 6 is in no group"


def test_a_plain_vector_is_one_token_per_feature():
    tokenizer = make_tokenizer(gym.spaces.Box(-1, 1, (5,)), token_size=3)
    assert tokenizer.num_tokens == 5 and tokenizer.groups == tuple((i,) for i in range(5))
    obs = torch.randn(2, 5)
    changed = obs.clone()
    changed[:, 3] += 1.0
    difference = (tokenizer(changed) - tokenizer(obs)).view(2, 5, 3).abs().sum(-1)
    assert torch.count_nonzero(difference[:, [0, 1, 2, 4]]) == 0


@pytest.mark.parametrize(
    ("groups", "expected"),
    [
        ([], "non-empty list"),
        ("01", "non-empty list"),
        ([[0], []], r"token_groups\[1\]"),
        ([[0, 7]], "not a feature index"),
        ([[0, -1]], "not a feature index"),
        ([[0, True]], "not a feature index"),
        ([[0, 1], [1, 2]], "feature 1 is in two"),
    ],
)
def test_malformed_token_groups_are_refused_naming_the_fault(groups, expected):
    with pytest.raises(ValueError, match=expected):
        check_token_groups(groups, 7)


def test_tokens_of_spaces_they_cannot_take_are_refused():
    with pytest.raises(ValueError, match="image's tokens are its cells"):
        make_tokenizer(IMAGE, 4, groups=((0,),))
    with pytest.raises(ValueError, match="integer cell values"):
        make_tokenizer(gym.spaces.Box(0.0, 1.0, (7, 7, 3), np.float32), 4)
    with pytest.raises(ValueError, match="not supported"):
        make_tokenizer(gym.spaces.Discrete(3), 4)


@pytest.mark.parametrize(("num_goals", "variant"), [(2, "authors"), (25, "authors"), (5, "redrawn")])
def test_moving_bandits_tokens_are_its_parts_and_cover_the_observation_once(num_goals, variant):
    env = MovingBanditsEnv(num_goals=num_goals, variant=variant)
    groups = token_groups("MovingBandits-v0", {"num_goals": num_goals, "variant": variant})
    check_token_groups(groups, env.observation_space.shape[0])
    assert sorted(i for group in groups for i in group) == list(range(env.observation_space.shape[0]))
    extra = 2 if variant == "authors" else 1  # index and noise, or the one-hot mark
    assert len(groups) == 1 + num_goals + extra
    obs, _ = env.reset(seed=3)
    named = env.observation_groups(obs)
    assert tuple(named["agent"]) == groups[0] and tuple(named["true_goal"]) in groups[1 : 1 + num_goals]
    if variant == "authors":
        assert groups[-1] == tuple(named["noise"]) and groups[-2] == tuple(named["mark"])
    assert token_groups("MiniGrid-DoorKey-5x5-v0") is None and token_groups("CartPole-v1") is None
