"""Learning tests (CI tier): SOC and OC solve a small MiniGrid task from a fixed seed.

On MiniGrid-Empty-5x5-v0 a uniformly random policy returns 0.20 on average
(39% of episodes reach the goal, ``benchmarks/env_stats.py`` style count);
the best possible return is 0.955. The budget allows 30,000 env steps; with
the library's defaults (a fixed alpha of 1e-3, gamma 0.99, Q(lambda)) SOC
reached 0.89 at 6,422 env steps and OC 0.85 at 3,204 when last measured.

A fixed entropy weight of 0.01 (what this test used with the thesis's gamma
0.95) is worth about 0.01 * 1.8 / (1 - 0.99) = 1.8 per episode at gamma 0.99,
more than the goal's 0.955, and SOC then learns to avoid the goal (measured:
return 0.0 from 11k to 30k env steps).
"""

from __future__ import annotations

import pytest

from soc_rllib import OCConfig, SOCConfig

THRESHOLD = 0.8
BUDGET_STEPS = 30_000
UNTRAINED_CEILING = 0.5


@pytest.mark.parametrize("config_cls", [SOCConfig, OCConfig], ids=["SOC", "OC"])
def test_learns_minigrid_empty_5x5(ray_session, config_cls):
    config = (
        config_cls()
        .environment("MiniGrid-Empty-5x5-v0")
        .training(lr=1e-3, train_batch_size_per_learner=320, num_steps_sampled_before_learning_starts=1000)
        .evaluation(evaluation_interval=1, evaluation_duration=20, evaluation_duration_unit="episodes")
        .debugging(seed=0)
    )
    algo = config.build_algo()
    try:
        untrained = algo.evaluate()["env_runners"]["episode_return_mean"]
        assert untrained < UNTRAINED_CEILING
        returns, steps = [], 0
        while steps < BUDGET_STEPS:
            result = algo.train()
            steps = result["env_runners"]["num_env_steps_sampled_lifetime"]
            returns.append(result["evaluation"]["env_runners"]["episode_return_mean"])
            if returns[-1] >= THRESHOLD:
                break
        assert returns[-1] >= THRESHOLD, f"evaluation returns {returns} never reached {THRESHOLD} in {steps} steps"
    finally:
        algo.stop()
