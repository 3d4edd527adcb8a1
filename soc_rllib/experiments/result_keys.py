"""The keys of every Tune result of a trial, and how each value comes from RLlib's ``train()`` results.

These are the columns of a trial's ``progress.csv``, the fields of its
``result.json`` lines and its TensorBoard tags (``ray/tune/<key>``); the
runner and the report use the names defined here, and the README lists them.

A trial reports once per evaluation point (every ``evaluation.interval_env_steps``
env steps), not once per training iteration: 50 lines for 500k env steps at the
thesis files' 10k interval, where a line per iteration would be 500. Every value
that is not a lifetime counter is a mean over the training iterations since the
previous report:

* ``learner/*``: RLlib reduces a learner metric over all updates of an
  iteration to their mean; the iterations' means are averaged weighted by the
  env steps each iteration trained, so the value is the mean over the updates
  of the interval (exact when the updates train equal batches);
* ``options/*`` and ``timers/*``: weighted by the env steps each iteration sampled, but for
  the mean option durations (steps per call), weighted by each iteration's calls, so that the
  interval's value is its steps over its calls (a step-weighted mean of the iterations' ratios
  let one iteration with an option that never ended outweigh many short calls);
* ``throughput/env_steps_per_s``: the env steps sampled in the interval over the
  seconds spent in ``algo.train()`` (evaluation and checkpoints excluded, as in
  ``benchmarks/throughput.py``).

A trial's key set is fixed when it starts (``trial_keys``): Tune's CSV logger takes
its columns from the first result, so a metric that appears only after learning
starts is reported as NaN until then instead of being left out.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping
from typing import Any

from ray.rllib.algorithms.algorithm_config import AlgorithmConfig
from ray.rllib.core import ALL_MODULES, DEFAULT_MODULE_ID
from ray.rllib.core.learner.learner import LR_KEY, Learner
from ray.rllib.utils.metrics import (
    ENV_RUNNER_RESULTS,
    ENV_RUNNER_SAMPLING_TIMER,
    EPISODE_RETURN_MEAN,
    LEARNER_RESULTS,
    LEARNER_UPDATE_TIMER,
    NUM_ENV_STEPS_SAMPLED,
    NUM_ENV_STEPS_SAMPLED_LIFETIME,
    NUM_ENV_STEPS_STORED,
    NUM_ENV_STEPS_TRAINED,
    NUM_ENV_STEPS_TRAINED_LIFETIME,
    NUM_EPISODES_STORED,
    REPLAY_BUFFER_RESULTS,
    TIMERS,
    TRAINING_ITERATION_TIMER,
)
from ray.tune.result import TIME_TOTAL_S, TIMESTEPS_TOTAL
from ray.tune.utils import flatten_dict

from soc_rllib.algorithms.reported_series import ReportedSeries
from soc_rllib.algorithms.soc.columns import (
    NUM_TRANSITIONS_TRAINED_LIFETIME,
    OPTION_MEAN_DURATION,
    OPTION_STATS,
    OPTION_TERMINATION_RATE,
)
from soc_rllib.algorithms.soc.option_counts import duration_steps_share

# Counters and evaluation (the last value at the report).
ENV_STEPS = "env_steps"
"""Env steps sampled by the trial so far (lifetime, restarts included): the x-axis of every curve."""
STEP_AXIS = TIMESTEPS_TOTAL
"""Tune's step key, the TensorBoard x-axis; always equal to ``env_steps``."""
ENV_STEPS_TRAINED = "env_steps_trained"
"""Transitions trained so far (lifetime): SOC-family's own counter (sequence padding included), else RLlib's."""
REPLAY_RATIO = "replay_ratio"
"""``env_steps_trained / env_steps``: SOC's ``replay_ratio`` setting is its target."""
REPLAY_BUFFER_ENV_STEPS = f"{REPLAY_BUFFER_RESULTS}/env_steps"
"""SOC-family: env steps held in the replay buffer at the report (restored with a checkpoint, less any evicted)."""
REPLAY_BUFFER_EPISODES = f"{REPLAY_BUFFER_RESULTS}/episodes"
"""SOC-family: episodes (and episode chunks still running) held in the replay buffer at the report."""
EVAL_RETURN = "eval_return"
"""Mean return of the evaluation episodes run at this report."""
AUC_TO_DATE = "auc_to_date"
"""Normalised AUC of the evaluation curve over [0, this report's env steps]: at the budget, the report's AUC."""
TRAIN_RETURN = "train_return"
"""RLlib's mean return of the latest training episodes."""
EVALUATIONS = "evaluations"
TRIAL_KEY = "trial_key"
NODE_ID = "node_id"
PID = "pid"
TASK = "task"
"""Trials with a change of task (an environment's ``schedule``): the task trained on, 0 before the first change."""
EPISODES = "episodes"
"""Trials with a change of task: training episodes so far (lifetime), the count its ``after_episodes`` reads."""
TRAIN_EPISODE_LEN = "train_episode_len"
"""Trials with a change of task: RLlib's mean length of the latest training episodes (steps per episode)."""
TASK_CHANGED_AT_EPISODES = "task_changed_at_episodes"
"""Trials with a change of task: the training episodes at which the last change was applied (NaN before any)."""
WALL_CLOCK_S = TIME_TOTAL_S
"""Tune's seconds since the trial started."""

# Means over the interval since the previous report.
ENV_STEPS_PER_S = "throughput/env_steps_per_s"
UPDATE_S = "timers/update_s"
"""RLlib's ``learner_update_timer``: seconds per learner update (SOC: per gradient step; A2C/PPO: per iteration)."""
SAMPLE_S = "timers/sample_s"
"""RLlib's ``env_runner_sampling_timer``: seconds per sampling call."""
ITERATION_S = "timers/iteration_s"
"""RLlib's ``training_iteration`` timer: seconds per ``train()`` call."""
EVALUATION_S = "timers/evaluation_s"
"""Seconds of this report's ``algo.evaluate()`` (the last one, not a mean)."""
LEARNER_PREFIX = "learner/"
OPTIONS_PREFIX = f"{OPTION_STATS}/"
MEAN_OPTION_DURATION = f"{OPTIONS_PREFIX}{OPTION_MEAN_DURATION}"
TERMINATION_RATE = f"{OPTIONS_PREFIX}{OPTION_TERMINATION_RATE}"

BEST_METRIC = EVAL_RETURN
BEST_MODE = "max"
"""Tune's metric and mode: the best trial has the highest last evaluation return."""

TIMERS_REPORTED = {
    UPDATE_S: LEARNER_UPDATE_TIMER,
    SAMPLE_S: ENV_RUNNER_SAMPLING_TIMER,
    ITERATION_S: TRAINING_ITERATION_TIMER,
}


def reported_series(config: AlgorithmConfig) -> ReportedSeries:
    """The config's own series (its class declares them: ``soc_rllib.algorithms.reported_series``)."""
    if not hasattr(config, "reported_series"):
        raise TypeError(
            f"{type(config).__name__} has no reported_series(): an algorithm's config declares the learner "
            "metrics, optimizers and option statistics its trials report (soc_rllib.algorithms.reported_series)"
        )
    return config.reported_series()


def learner_metrics(config: AlgorithmConfig) -> tuple[str, ...]:
    """The names the trial's learner logs under ``learners/default_policy`` (RLlib's counters left out)."""
    series = reported_series(config)
    names = [*series.learner_metrics, Learner.TOTAL_LOSS_KEY]
    names += [f"{optimizer}_{LR_KEY}" for optimizer in series.optimizers]
    # RLlib logs each optimizer's gradient norm when it clips by global norm or is asked to.
    if config.log_gradients or (config.grad_clip and config.grad_clip_by == "global_norm"):
        names += [f"gradients_{optimizer}_global_norm" for optimizer in series.optimizers]
    return tuple(names)


def option_metrics(config: AlgorithmConfig) -> tuple[str, ...]:
    """The option statistics the trial's EnvRunners log under ``options`` (none for algorithms without options)."""
    return reported_series(config).option_metrics


def replay_buffer_keys(config: AlgorithmConfig) -> tuple[str, ...]:
    """The replay buffer's size keys of the off-policy algorithms; none for on-policy ones."""
    return (REPLAY_BUFFER_ENV_STEPS, REPLAY_BUFFER_EPISODES) if reported_series(config).replay_buffer else ()


def trial_keys(config: AlgorithmConfig) -> tuple[str, ...]:
    """Every key a trial of this config reports, in report order (Tune adds its own, e.g. ``time_total_s``)."""
    return (
        ENV_STEPS,
        STEP_AXIS,
        ENV_STEPS_TRAINED,
        REPLAY_RATIO,
        *replay_buffer_keys(config),
        EVAL_RETURN,
        AUC_TO_DATE,
        TRAIN_RETURN,
        ENV_STEPS_PER_S,
        *TIMERS_REPORTED,
        EVALUATION_S,
        *(LEARNER_PREFIX + name for name in learner_metrics(config)),
        *(OPTIONS_PREFIX + name for name in option_metrics(config)),
        *reported_series(config).algorithm_metrics,
        EVALUATIONS,
        TRIAL_KEY,
        NODE_ID,
        PID,
    )


class IntervalMetrics:
    """The training iterations since the last report, reduced to the report's values (see the module docstring)."""

    def __init__(self, config: AlgorithmConfig) -> None:
        self._learner = learner_metrics(config)
        self._options = option_metrics(config)
        self._algorithm = reported_series(config).algorithm_metrics
        self._sums: dict[str, float] = {}
        self._weights: dict[str, float] = {}
        self._train_s = 0.0
        self._sampled = 0.0
        self._last: Mapping[str, Any] = {}

    def add(self, result: Mapping[str, Any], train_s: float) -> None:
        """One ``algo.train()`` result and the wall-clock seconds that call took."""
        sampled = float(result[ENV_RUNNER_RESULTS].get(NUM_ENV_STEPS_SAMPLED, 0))
        self._train_s += train_s
        self._sampled += sampled
        learners = result.get(LEARNER_RESULTS, {})
        trained = float(learners.get(ALL_MODULES, {}).get(NUM_ENV_STEPS_TRAINED, 0))
        module = flatten_dict(dict(learners.get(DEFAULT_MODULE_ID, {})), delimiter="/")  # mechanisms nest per option
        for name in self._learner:
            self._add(LEARNER_PREFIX + name, module.get(name), trained)
        options = result.get(OPTION_STATS, {})
        for name in self._options:
            value, share = options.get(name), duration_steps_share(name)
            if share is None:
                self._add(OPTIONS_PREFIX + name, value, sampled)
            elif isinstance(value, numbers.Real) and value > 0:  # steps per call: weighted by the calls
                steps = sampled * float(options.get(share, 0.0)) if share else sampled
                self._add(OPTIONS_PREFIX + name, value, steps / value)
        timers = result.get(TIMERS, {})
        for key, timer in TIMERS_REPORTED.items():
            self._add(key, timers.get(timer), sampled)
        self._last = result

    def _add(self, key: str, value: Any, weight: float) -> None:
        if weight > 0 and isinstance(value, numbers.Real) and math.isfinite(value):
            self._sums[key] = self._sums.get(key, 0.0) + weight * float(value)
            self._weights[key] = self._weights.get(key, 0.0) + weight

    def values(self) -> dict[str, float]:
        """Counters of the last iteration and the interval's means; NaN for what no iteration had."""
        last = self._last
        env_steps = int(last[ENV_RUNNER_RESULTS][NUM_ENV_STEPS_SAMPLED_LIFETIME])
        trained = last.get(NUM_TRANSITIONS_TRAINED_LIFETIME)
        if trained is None:
            trained = last.get(LEARNER_RESULTS, {}).get(ALL_MODULES, {}).get(NUM_ENV_STEPS_TRAINED_LIFETIME, 0)
        buffer = last.get(REPLAY_BUFFER_RESULTS, {})
        means = {
            key: self._sums[key] / self._weights[key] if key in self._weights else math.nan
            for key in (
                *TIMERS_REPORTED,
                *(LEARNER_PREFIX + name for name in self._learner),
                *(OPTIONS_PREFIX + name for name in self._options),
            )
        }
        return {
            ENV_STEPS: env_steps,
            STEP_AXIS: env_steps,
            ENV_STEPS_TRAINED: int(trained),
            REPLAY_RATIO: float(trained) / max(env_steps, 1),
            REPLAY_BUFFER_ENV_STEPS: int(buffer.get(NUM_ENV_STEPS_STORED, 0)),
            REPLAY_BUFFER_EPISODES: int(buffer.get(NUM_EPISODES_STORED, 0)),
            TRAIN_RETURN: finite_or_nan(last[ENV_RUNNER_RESULTS].get(EPISODE_RETURN_MEAN)),
            ENV_STEPS_PER_S: self._sampled / self._train_s if self._train_s > 0 else math.nan,
            **means,
            **{name: finite_or_nan(last.get(name)) for name in self._algorithm},
        }


def finite_or_nan(value: Any) -> float:
    return float(value) if value is not None and math.isfinite(float(value)) else math.nan
