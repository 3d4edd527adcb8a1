"""SOC-family configs that train within seconds, shared by the test modules.

Importable as ``fast_config`` because pytest puts this directory (that of the
suite's ``conftest.py``) on ``sys.path``.
"""

from __future__ import annotations

from soc_rllib import SOCConfig

MINIGRID = "MiniGrid-Empty-5x5-v0"
# Few steps before learning, small batches of short sequences, a low replay ratio.
FAST_TRAINING = {
    "num_steps_sampled_before_learning_starts": 100,
    "train_batch_size_per_learner": 80,
    "sequence_length": 10,
    "burn_in_length": 2,
    "replay_ratio": 4.0,
}


def fast_config(config_cls=SOCConfig, env=MINIGRID, **training):
    """``config_cls`` on ``env`` with FAST_TRAINING (``training`` overrides it), sampling in-process, seed 0."""
    return (
        config_cls()
        .environment(env)
        .training(**{**FAST_TRAINING, **training})
        .env_runners(num_env_runners=0, num_envs_per_env_runner=2, rollout_fragment_length=20)
        .reporting(min_sample_timesteps_per_iteration=200)
        .debugging(seed=0)
    )
