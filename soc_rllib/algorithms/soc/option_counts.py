"""Option usage, duration and termination rate from per-step option records.

Training (``SOC._log_option_statistics``, over the fragments of one iteration)
and the checkpoint analysis (``soc_rllib.analysis.statistics``, over whole
episodes) both reduce their records here, so their numbers share one definition.
A call of an option starts at every step where a new option was picked
(``option_switched``: an episode start or beta firing), so the tallies of the
fragments of an episode add up to those of the whole episode.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from soc_rllib.algorithms.soc.columns import OPTION_MEAN_DURATION, OPTION_TERMINATION_RATE

USAGE_OPTION = "usage_option_{}"
DURATION_OPTION = "mean_duration_option_{}"


def option_metric_names(num_options: int) -> tuple[str, ...]:
    """The keys of :meth:`OptionCounts.metrics`, in the order they are logged."""
    per_option = [
        name for option in range(num_options) for name in (USAGE_OPTION.format(option), DURATION_OPTION.format(option))
    ]
    return (*per_option, OPTION_MEAN_DURATION, OPTION_TERMINATION_RATE)


def duration_steps_share(name: str) -> str | None:
    """For a steps-per-call metric, the usage metric of the steps it divides ("" for all steps); else None.

    Steps per call over several tallies is their steps over their calls, not the mean of their ratios:
    a reducer recovers each tally's calls as its steps over its duration (a call that goes on from an
    earlier tally counts there, one call, where its steps are all the option's steps).
    """
    if name == OPTION_MEAN_DURATION:
        return ""
    prefix = DURATION_OPTION.format("")
    if name.startswith(prefix):
        return USAGE_OPTION.format(name[len(prefix) :])
    return None


@dataclass(frozen=True)
class OptionCounts:
    """Steps and calls of each option and beta firings: sums, so records can be tallied piece by piece."""

    steps: np.ndarray  # [O] steps each option acted
    calls: np.ndarray  # [O] steps where each option was newly picked
    beta_firings: int

    @classmethod
    def zeros(cls, num_options: int) -> OptionCounts:
        return cls(np.zeros(num_options, dtype=np.int64), np.zeros(num_options, dtype=np.int64), 0)

    @classmethod
    def of_steps(
        cls, option: np.ndarray, option_switched: np.ndarray, beta_fired: np.ndarray, num_options: int
    ) -> OptionCounts:
        """Tally ``[N]`` records: the option in use, whether it was newly picked, whether beta fired."""
        switched = option_switched.astype(bool)
        return cls(
            np.bincount(option, minlength=num_options),
            np.bincount(option[switched], minlength=num_options),
            int(beta_fired.sum()),
        )

    def __add__(self, other: OptionCounts) -> OptionCounts:
        return OptionCounts(self.steps + other.steps, self.calls + other.calls, self.beta_firings + other.beta_firings)

    @property
    def num_steps(self) -> int:
        return int(self.steps.sum())

    def usage(self) -> np.ndarray:
        """``[O]`` fraction of the steps each option acted."""
        return self.steps / self.num_steps

    def mean_duration_per_option(self) -> np.ndarray:
        """``[O]`` steps per call of each option; 0 for an option never called."""
        return self.steps / np.maximum(self.calls, 1)

    def mean_duration_steps(self) -> float:
        """Steps per call over all options."""
        return self.num_steps / max(int(self.calls.sum()), 1)

    def termination_rate(self) -> float:
        """Beta firings per step."""
        return self.beta_firings / self.num_steps

    def metrics(self) -> dict[str, float]:
        """Everything above under the names of :func:`option_metric_names`."""
        values = []
        for usage, duration in zip(self.usage(), self.mean_duration_per_option()):
            values += [float(usage), float(duration)]
        values += [float(self.mean_duration_steps()), float(self.termination_rate())]
        return dict(zip(option_metric_names(len(self.steps)), values))
