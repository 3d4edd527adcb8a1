"""Evaluation that counts a fixed set of episodes, not the first ones to finish.

RLlib's ``evaluation_duration_unit="episodes"`` on an EnvRunner with several
envs keeps the first ``n`` episodes to *end*. Short episodes end first, and in a
sparse-reward task the short ones are the successes (a failure runs to the time
limit), so the mean return over-states the policy's: on 8 envs and 20 episodes, a
policy that reaches DoorKey's goal in half of its episodes is scored at about 0.6
(``benchmarks/results/evaluation_bias.md``). Here each env is given its quota of
episodes before sampling starts (``n // num_envs``, one more for the first
``n % num_envs``) and only the first episodes each env completes count: which
episodes count depends on their order within an env, never on how they went, so
the mean is unbiased. Extra episodes of fast envs are sampled and dropped. The
experiments give the evaluation one env per counted episode: each env's quota is then
one episode, and an evaluation takes as many vector steps as its longest episode
(on DoorKey-6x6 from an untrained policy, 0.6x the seconds of 8 envs with 3 episodes
each: ``benchmarks/results/evaluation_speed.md``).

An evaluation draws its random numbers (sampled actions, options, terminations)
from a stream of its own, seeded from the trial's seed and iteration, and leaves
the process's torch generator where it was: the Learner, which shares that
generator when it runs in the same process, trains the same weights whether and
however often the trial is evaluated.

:func:`unbiased_episode_evaluation` is the algorithm's ``custom_evaluation_function``;
RLlib's own episode metrics (``episode_return_mean``, ``episode_len_mean``, ...)
are then computed over exactly the counted episodes. :func:`counted_evaluation`
sets it up on any config, for ``algo.evaluate()`` in a script of one's own.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from ray.rllib.utils.metrics import ENV_RUNNER_RESULTS, EVALUATION_RESULTS, NUM_ENV_STEPS_SAMPLED, NUM_EPISODES

COUNTED_EPISODES = "_counted_evaluation_episodes"
"""The EnvRunner's attribute (set by the evaluation, filled by the callback): episode ids per env, in order."""
STEPS_PER_CALL = 16
"""Vector steps per ``sample()`` call while quotas are unmet: the most an evaluation overshoots by."""


def episode_quotas(num_episodes: int, num_envs: int) -> list[int]:
    """How many of each env's episodes count: ``num_episodes`` split as evenly as the envs allow."""
    if num_episodes < 1 or num_envs < 1:
        raise ValueError(f"need at least one episode and one env, got {num_episodes} episodes and {num_envs} envs")
    return [num_episodes // num_envs + (index < num_episodes % num_envs) for index in range(num_envs)]


def record_episode_end(*, episode, env_runner, env_index: int, **_: Any) -> None:
    """``on_episode_end`` of the evaluation EnvRunner: note which env finished which episode, in order."""
    counted = getattr(env_runner, COUNTED_EPISODES, None)
    if counted is not None:
        counted[env_index].append(episode.id_)


def counted_episode_metrics(env_runner, num_episodes: int) -> dict:
    """Sample ``num_episodes`` counted episodes on ``env_runner`` from a reset; its reduced metrics over them.

    ``env_runner`` is a ``SingleAgentEnvRunner`` whose config has :func:`record_episode_end` as
    ``callbacks_on_episode_end``.
    """
    callbacks = env_runner.config.callbacks_on_episode_end
    if record_episode_end not in (callbacks if isinstance(callbacks, (list, tuple)) else [callbacks]):
        # Without it no episode is ever counted, and sampling would not end.
        raise ValueError(
            "counted evaluation needs evaluation_config={'callbacks_on_episode_end': record_episode_end} "
            "(soc_rllib.experiments.evaluation)"
        )
    quotas = episode_quotas(num_episodes, env_runner.num_envs)
    counted: list[list[str]] = [[] for _ in quotas]
    setattr(env_runner, COUNTED_EPISODES, counted)
    try:
        force_reset = True  # episodes left over from the last evaluation acted with older weights
        while any(len(ids) < quota for ids, quota in zip(counted, quotas, strict=True)):
            env_runner.sample(num_timesteps=STEPS_PER_CALL * env_runner.num_envs, force_reset=force_reset)
            force_reset = False
    finally:
        setattr(env_runner, COUNTED_EPISODES, None)
    keep = {episode_id for ids, quota in zip(counted, quotas, strict=True) for episode_id in ids[:quota]}
    # RLlib computes its episode metrics from this list at get_metrics(): leave the counted episodes only.
    env_runner._done_episodes_for_metrics[:] = [
        episode for episode in env_runner._done_episodes_for_metrics if episode.id_ in keep
    ]
    # num_episodes: the counted ones, not every episode that ended (the dropped ones included).
    env_runner.metrics.delete(NUM_EPISODES, key_error=False)
    env_runner.metrics.log_value(NUM_EPISODES, len(keep), reduce="sum")
    results = env_runner.get_metrics()
    env_runner._ongoing_episodes_for_metrics.clear()  # chunks of episodes that will never be counted
    return results


def evaluation_seed(seed: int | None, iteration: int) -> int | None:
    """The seed of the evaluation after ``iteration`` training iterations of a trial seeded ``seed``; None: unseeded."""
    if seed is None:
        return None
    return int(np.random.SeedSequence([seed, iteration]).generate_state(1, np.uint64)[0])


def unbiased_episode_evaluation(algorithm, eval_env_runner_group) -> tuple[dict, int, int]:
    """RLlib's ``custom_evaluation_function``: ``evaluation_duration`` counted episodes on the local EnvRunner.

    The episodes sample from their own torch stream (:func:`evaluation_seed`); the process's generator is
    restored afterwards. The metrics go into the algorithm's logger under ``evaluation/env_runners``, where
    ``algo.evaluate()`` reads them; returns RLlib's ``(results, env_steps, agent_steps)``.
    """
    env_runner = eval_env_runner_group.local_env_runner
    if env_runner is None:
        raise ValueError(
            "the unbiased evaluation runs on the local evaluation EnvRunner: set evaluation_num_env_runners=0"
        )
    seed = evaluation_seed(algorithm.config.seed, algorithm.iteration)
    with torch.random.fork_rng(devices=[]):
        if seed is None:
            torch.seed()  # fresh entropy: not a copy of the stream the Learner goes on drawing from
        else:
            torch.manual_seed(seed)
        results = counted_episode_metrics(env_runner, int(algorithm.config.evaluation_duration))
    env_steps = int(results[NUM_ENV_STEPS_SAMPLED].peek())
    algorithm.metrics.aggregate([results], key=(EVALUATION_RESULTS, ENV_RUNNER_RESULTS))
    return {}, env_steps, env_steps


def counted_evaluation(config, episodes: int, *, explore: bool = True, interval: int = 1, num_envs: int | None = None):
    """``config.evaluation(...)`` over ``episodes`` counted episodes: what every experiment trial evaluates with.

    ``interval``: RLlib's ``evaluation_interval`` (train() calls between evaluations); ``algo.evaluate()``
    works whatever it is. ``explore=True`` samples actions (and SOC's options and beta) as in training;
    False acts greedily. The evaluation runs on the local evaluation EnvRunner, with ``num_envs`` envs (None:
    one per episode). Returns ``config``.
    """
    num_envs = episodes if num_envs is None else num_envs
    return config.evaluation(
        evaluation_interval=interval,
        evaluation_duration=episodes,
        evaluation_duration_unit="episodes",
        evaluation_num_env_runners=0,
        custom_evaluation_function=unbiased_episode_evaluation,
        evaluation_config={
            "explore": explore,
            "callbacks_on_episode_end": record_episode_end,
            "num_envs_per_env_runner": num_envs,
        },
    )
