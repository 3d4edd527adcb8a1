"""What each option reads under token inputs: the score-weighted attention of its mechanisms, by part."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch
from fast_config import MINIGRID, fast_config

from soc_rllib.analysis import analyze, inspect_checkpoint, load_module, run_episodes
from soc_rllib.analysis.option_analysis import TOKEN_READING_FIGURE
from soc_rllib.analysis.token_reading import grouped_parts, reading_summary, token_readings
from soc_rllib.envs import MOVING_BANDITS, make_env

AUTHORS_5 = {"num_goals": 5, "variant": "authors"}


@pytest.fixture(scope="module")
def token_checkpoints(ray_session, tmp_path_factory):
    paths = {}
    for env, env_config in ((MOVING_BANDITS, AUTHORS_5), (MINIGRID, {})):
        config = fast_config(mechanism_inputs="tokens", token_size=4).environment(env, env_config=env_config)
        algo = config.build_algo()
        try:
            algo.train()
            paths[env] = algo.save_to_path(tmp_path_factory.mktemp(env))
        finally:
            algo.stop()
    return paths


def test_a_reading_is_the_score_weighted_attention_of_the_options_active_mechanisms(token_checkpoints):
    module = load_module(inspect_checkpoint(token_checkpoints[MOVING_BANDITS]))
    env = make_env(MOVING_BANDITS, AUTHORS_5)
    rollout = run_episodes(module, env, 2, seed=0, explore=True)
    readings = token_readings(module, rollout, batch_size=7)
    assert readings.shape == (rollout.num_steps, 1 + 5 + 2 + 1)  # agent, 5 goals, index, noise; null
    np.testing.assert_allclose(readings.sum(-1), 1.0, rtol=1e-5)

    t = rollout.num_steps // 2  # one step by hand
    core = module.policy.core
    option = int(rollout.option[t])
    with torch.no_grad():
        scores, mask = core.mechanism_selection()
        attention = core.token_attention(module.policy.encode(torch.as_tensor(rollout.obs[t : t + 1])))[0]
        active = mask[option].nonzero().flatten()
        weights = scores[option, active] / scores[option, active].sum()
        expected = (weights[:, None] * attention[active]).sum(0).numpy()
    np.testing.assert_allclose(readings[t], expected, rtol=1e-5)

    summary = reading_summary(
        readings, rollout, module.num_options, grouped_parts(module, env.unwrapped.observation_groups)
    )
    assert summary["parts"] == ["agent", "mark", "noise", "other_goals", "true_goal", "null"]
    for option_summary in summary["per_option"].values():
        if option_summary is not None:
            assert sum(option_summary[name] for name in summary["parts"]) == pytest.approx(1.0)


def test_analyze_writes_each_options_reading_for_image_cells_and_for_named_parts(token_checkpoints, tmp_path):
    for env, env_config in ((MINIGRID, {}), (MOVING_BANDITS, AUTHORS_5)):
        out = tmp_path / env
        result = analyze(token_checkpoints[env], env, episodes=2, out=out, env_config=env_config)
        reading = json.loads((out / "option_analysis.json").read_text())["token_reading"]
        assert reading == result["token_reading"] and (out / TOKEN_READING_FIGURE).stat().st_size > 0
        if env == MINIGRID:
            assert {"wall", "empty", "goal"} <= set(reading["parts"]), reading["parts"]
        steps = sum(s["steps"] for s in reading["per_option"].values() if s is not None)
        assert steps == result["statistics"]["num_steps"]
