"""Input saliency of the intra-option policy: the gradient mass per part of the observation."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch
from fast_config import fast_config

from soc_rllib import OCConfig, SOCConfig
from soc_rllib.analysis import analyze, inspect_checkpoint, load_module, run_episodes
from soc_rllib.analysis.option_analysis import SALIENCY_FIGURE
from soc_rllib.analysis.saliency import group_saliency, policy_input_saliency
from soc_rllib.envs import MOVING_BANDITS, MovingBanditsEnv, make_env

AUTHORS_5 = {"num_goals": 5, "variant": "authors"}


def test_observation_groups_partition_the_features_and_follow_the_true_goal():
    for variant, true_goal in (("redrawn", 3), ("authors", 0)):
        env = MovingBanditsEnv(num_goals=5, variant=variant)
        obs, _ = env.reset(seed=0)
        if variant == "redrawn":
            obs[12:] = np.eye(5)[true_goal]
        groups = env.observation_groups(obs)
        indices = np.concatenate(list(groups.values()))
        assert sorted(indices.tolist()) == list(range(len(obs))), variant
        np.testing.assert_array_equal(groups["true_goal"], [2 + 2 * true_goal, 3 + 2 * true_goal])
        assert len(groups["other_goals"]) == 8
    assert set(groups) == {"agent", "true_goal", "other_goals", "mark", "noise"}
    assert len(groups["noise"]) == 10 and groups["mark"].tolist() == [12]


def test_group_saliency_pools_steps_and_divides_by_the_group_sizes():
    saliency = np.array([[1.0, 2.0, 0.0, 1.0], [0.0, 0.0, 4.0, 0.0]])
    observations = np.array([[0.0], [1.0]])  # step 1 swaps which feature is "b"

    def groups(obs):
        return {
            "a": np.array([0]),
            "b": np.array([1] if obs[0] == 0 else [2]),
            "c": np.array([2, 3] if obs[0] == 0 else [1, 3]),
        }

    result = group_saliency(saliency, observations, np.array([0, 1]), 2, groups)
    # Pooled mass: a 1, b 2 + 4 = 6, c 1 + 0 = 1 of 8; features a 2, b 2, c 4 of 8.
    assert result["all_steps"]["share"] == pytest.approx({"a": 1 / 8, "b": 6 / 8, "c": 1 / 8})
    assert result["all_steps"]["per_feature"] == pytest.approx({"a": 0.5, "b": 3.0, "c": 0.25})
    assert result["per_option"][1]["share"] == pytest.approx({"a": 0.0, "b": 1.0, "c": 0.0})
    assert result["per_option"][0]["steps"] == 1 and result["features_per_group"] == {"a": 1, "b": 1, "c": 2}


@pytest.fixture(scope="module")
def bandit_checkpoints(ray_session, tmp_path_factory):
    paths = {}
    for config_cls in (SOCConfig, OCConfig):
        algo = fast_config(config_cls, MOVING_BANDITS).environment(MOVING_BANDITS, env_config=AUTHORS_5).build_algo()
        try:
            algo.train()
            paths[config_cls.__name__] = algo.save_to_path(tmp_path_factory.mktemp(config_cls.__name__))
        finally:
            algo.stop()
    return paths


@pytest.mark.parametrize("algorithm", ["SOCConfig", "OCConfig"])
def test_saliency_is_the_per_step_gradient_and_zero_for_inputs_the_encoder_drops(bandit_checkpoints, algorithm):
    module = load_module(inspect_checkpoint(bandit_checkpoints[algorithm]))
    env = make_env(MOVING_BANDITS, AUTHORS_5)
    rollout = run_episodes(module, env, 2, seed=0, explore=True)
    saliency = policy_input_saliency(module, rollout, batch_size=7)  # batches that split episodes
    assert saliency.shape == (rollout.num_steps, env.observation_space.shape[0]) and (saliency >= 0).all()

    t = rollout.num_steps // 2  # one step by hand: E_a |d log pi(a) / d x| from the recorded state
    obs = torch.as_tensor(rollout.obs[t : t + 1]).requires_grad_(True)
    state = {key: torch.as_tensor(value[t : t + 1]) for key, value in rollout.policy_state.items()}
    option = torch.as_tensor(rollout.option[t : t + 1]).unsqueeze(1)
    logits, _ = module.policy.unroll(module.policy.encode(obs).unsqueeze(1), option, state)
    log_probs = torch.log_softmax(logits[0, 0], dim=-1)
    expected = sum(
        log_probs[a].exp().item() * torch.autograd.grad(log_probs[a], obs, retain_graph=True)[0].abs()[0]
        for a in range(5)
    )
    np.testing.assert_allclose(saliency[t], expected.numpy(), rtol=1e-4, atol=1e-7)

    noise = env.unwrapped.observation_groups(rollout.obs[0])["noise"]
    assert saliency[:, noise].sum() > 0
    with torch.no_grad():
        module.policy.encoder.first.weight[:, noise] = 0.0
    assert policy_input_saliency(module, rollout)[:, noise].sum() == 0.0


def test_analyze_writes_the_saliency_of_a_moving_bandits_checkpoint(bandit_checkpoints, tmp_path):
    result = analyze(bandit_checkpoints["SOCConfig"], MOVING_BANDITS, episodes=2, out=tmp_path, env_config=AUTHORS_5)
    saliency = json.loads((tmp_path / "option_analysis.json").read_text())["input_saliency"]
    assert saliency == result["input_saliency"]
    assert saliency["groups"] == ["agent", "true_goal", "other_goals", "mark", "noise"]
    assert sum(saliency["all_steps"]["share"].values()) == pytest.approx(1.0)
    assert saliency["features_per_group"] == {"agent": 2, "true_goal": 2, "other_goals": 8, "mark": 1, "noise": 10}
    steps = [s["steps"] for s in saliency["per_option"] if s is not None]
    assert sum(steps) == result["statistics"]["num_steps"]
    assert (tmp_path / SALIENCY_FIGURE).stat().st_size > 0


def test_cli_analyze_takes_an_env_config_and_prints_the_shares(bandit_checkpoints, tmp_path, capsys):
    from soc_rllib.cli import main

    checkpoint = str(bandit_checkpoints["SOCConfig"])
    args = ["analyze", checkpoint, "--env", MOVING_BANDITS, "--episodes", "1", "--out", str(tmp_path)]
    assert main([*args, "--env-config", "{num_goals: 5, variant: authors}"]) == 0
    assert "policy input gradient share: agent " in capsys.readouterr().out
    assert main([*args, "--env-config", "[5]"]) == 2
    assert "--env-config must be a YAML mapping" in capsys.readouterr().err
    assert main(args) == 2  # the default 2-goal redrawn env has another observation space
    assert "does not match the checkpoint" in capsys.readouterr().err
