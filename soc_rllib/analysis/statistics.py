"""Option statistics from recorded per-step options (vectorised numpy).

Duration. An option runs call-and-return: it is *called* when the policy over
options picks it (at an episode start, or when beta of the option in use fires)
and runs until beta fires or the episode ends. The duration of a call is its
number of steps. When beta fires and the policy over options picks the same
option again, that is a new call (the old one terminated, the new one starts
with a fresh decision): calls are split at every switch, every beta firing and
every episode end. Usage, the mean duration (steps / option starts) and the
termination rate come from ``OptionCounts``, as SOC's training metrics
(``options/...``) do, so both agree. The lengths of runs of the same option
that ignore such re-selections are reported as well
(``mean_run_length_steps``), with the number of re-selections. A call
still running when its episode ends is cut there (``ended_by: "episode_end"``).

Termination rate: beta firings per step (SOC's training metric); per option,
calls of that option ended by beta per step of that option.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from soc_rllib.algorithms.soc.option_counts import OptionCounts
from soc_rllib.analysis.rollout import NO_SUBTASK, SUBTASKS, Rollout

CORRELATION_MEASURE_DISCRETE = (
    "Pearson correlation of the options' action probabilities pi(a|s,option) "
    "on the same {n} visited states x {a} actions"
)
CORRELATION_MEASURE_CONTINUOUS = (
    "Pearson correlation of the options' mean actions tanh(mu(s,option)) on the same {n} visited states x {a} dims"
)


def episode_starts(episode: np.ndarray) -> np.ndarray:
    """``[N]`` bool: the first step of each episode."""
    starts = np.ones(len(episode), dtype=bool)
    starts[1:] = episode[1:] != episode[:-1]
    return starts


def option_calls(
    option: np.ndarray, option_switched: np.ndarray, beta_fired: np.ndarray, episode: np.ndarray
) -> dict[str, np.ndarray]:
    """Every call of an option: its option, first step, length and whether beta ended it.

    A call starts where a new option was picked, beta fired, the option changed or an
    episode began (the last three imply the first for SOC's module; all are checked so
    that a record that breaks the rule still splits correctly).
    """
    n = len(option)
    changed = np.ones(n, dtype=bool)
    changed[1:] = option[1:] != option[:-1]
    start_mask = option_switched | beta_fired | changed | episode_starts(episode)
    starts = np.flatnonzero(start_mask)
    ends = np.append(starts[1:], n)  # exclusive
    inner = ends < n
    ended_by_episode_end = ~inner | (episode[np.minimum(ends, n - 1)] != episode[starts])
    ended_by_beta = np.zeros(len(starts), dtype=bool)
    ended_by_beta[inner] = beta_fired[ends[inner]]
    ended_by_beta &= ~ended_by_episode_end
    return {
        "option": option[starts],
        "start": starts,
        "length": ends - starts,
        "episode": episode[starts],
        "ended_by_beta": ended_by_beta,
        "ended_by_episode_end": ended_by_episode_end,
    }


def _duration_summary(lengths: np.ndarray) -> dict[str, Any]:
    if len(lengths) == 0:
        return {"num_calls": 0, "mean": None, "median": None, "std": None, "min": None, "max": None, "histogram": {}}
    values, counts = np.unique(lengths, return_counts=True)
    return {
        "num_calls": len(lengths),
        "mean": float(lengths.mean()),
        "median": float(np.median(lengths)),
        "std": float(lengths.std()),
        "min": int(lengths.min()),
        "max": int(lengths.max()),
        "histogram": {str(int(v)): int(c) for v, c in zip(values, counts)},
    }


def option_statistics(rollout: Rollout, num_options: int) -> dict[str, Any]:
    """Usage, durations, termination rates and (DoorKey) sub-tasks, per option and overall."""
    n = rollout.num_steps
    options = rollout.option
    counts = OptionCounts.of_steps(options, rollout.option_switched, rollout.beta_fired, num_options)
    steps_per_option = counts.steps
    usage = counts.usage()
    calls = option_calls(options, rollout.option_switched, rollout.beta_fired, rollout.episode)
    # Runs of one option identity: split at changes and episode starts only.
    run_start = episode_starts(rollout.episode)
    run_start[1:] |= options[1:] != options[:-1]
    run_lengths = np.diff(np.append(np.flatnonzero(run_start), n))
    reselected = rollout.beta_fired.copy()
    reselected[1:] &= options[1:] == options[:-1]
    reselected[0] = False

    ended_by_beta_per_option = np.bincount(calls["option"][calls["ended_by_beta"]], minlength=num_options)
    per_option = []
    for o in range(num_options):
        lengths = calls["length"][calls["option"] == o]
        per_option.append(
            {
                "option": o,
                "steps": int(steps_per_option[o]),
                "usage": float(usage[o]),
                "duration": _duration_summary(lengths),
                "termination_rate": float(ended_by_beta_per_option[o] / steps_per_option[o])
                if steps_per_option[o]
                else None,
            }
        )
    stats: dict[str, Any] = {
        "num_steps": int(n),
        "num_episodes": rollout.num_episodes,
        "usage": [float(u) for u in usage],
        "duration": _duration_summary(calls["length"]),
        "mean_duration_steps": counts.mean_duration_steps(),
        "mean_run_length_steps": float(run_lengths.mean()),
        "num_reselections": int(reselected.sum()),
        "termination_rate": counts.termination_rate(),
        "per_option": per_option,
        "episode_return": [float(r) for r in rollout.episode_return],
        "episode_length": [int(v) for v in np.bincount(rollout.episode, minlength=rollout.num_episodes)],
    }
    if (rollout.subtask != NO_SUBTASK).any():
        stats["subtasks"] = subtask_statistics(rollout.option, rollout.subtask, num_options)
    return stats


def subtask_statistics(option: np.ndarray, subtask: np.ndarray, num_options: int) -> dict[str, Any]:
    """Which DoorKey sub-task each option is active in, and which options run each sub-task."""
    counts = np.zeros((num_options, len(SUBTASKS)), dtype=np.int64)
    np.add.at(counts, (option, subtask), 1)
    per_option = counts / np.maximum(counts.sum(axis=1, keepdims=True), 1)
    per_subtask = counts / np.maximum(counts.sum(axis=0, keepdims=True), 1)
    return {
        "names": list(SUBTASKS),
        "steps": counts.tolist(),  # [option][subtask]
        "fraction_of_option_steps": per_option.tolist(),  # rows sum to 1 for a used option
        "option_share_of_subtask_steps": per_subtask.tolist(),  # columns sum to 1 for a visited sub-task
    }


def option_correlation(distributions: np.ndarray, discrete: bool) -> dict[str, Any]:
    """Correlation between options from their action distributions on the same states ``[O, N, D]``.

    Entry ``(i, j)`` is the Pearson correlation of option i's and option j's
    distributions, flattened over states and actions; NaN (null in JSON) where an
    option's distribution is constant.
    """
    num_options, n, d = distributions.shape
    with np.errstate(invalid="ignore", divide="ignore"):  # a constant option divides 0 by 0: NaN
        matrix = np.atleast_2d(np.corrcoef(distributions.reshape(num_options, n * d)))
    diagonal = np.isfinite(np.diag(matrix))
    matrix[np.diag_indices(num_options)] = np.where(diagonal, 1.0, np.nan)
    template = CORRELATION_MEASURE_DISCRETE if discrete else CORRELATION_MEASURE_CONTINUOUS
    return {
        "measure": template.format(n=n, a=d),
        "matrix": [[None if not np.isfinite(v) else float(v) for v in row] for row in matrix],
    }


def episode_segments(rollout: Rollout, num_options: int) -> list[list[dict[str, Any]]]:
    """Per episode, the option calls with their first and last step (inclusive, counted in the episode)."""
    calls = option_calls(rollout.option, rollout.option_switched, rollout.beta_fired, rollout.episode)
    first_step = np.flatnonzero(episode_starts(rollout.episode))
    segments: list[list[dict[str, Any]]] = [[] for _ in range(rollout.num_episodes)]
    for option, start, length, episode, by_beta, by_end in zip(
        calls["option"],
        calls["start"],
        calls["length"],
        calls["episode"],
        calls["ended_by_beta"],
        calls["ended_by_episode_end"],
    ):
        offset = int(start - first_step[episode])
        segments[int(episode)].append(
            {
                "option": int(option),
                "start": offset,
                "end": offset + int(length) - 1,
                "length": int(length),
                "ended_by": "beta" if by_beta else "episode_end" if by_end else "switch",
            }
        )
    return segments
