"""ASHA that judges a sampled point on all its seeds at once.

Tune's ``ASHAScheduler`` ranks every trial alone. A search repeats each point over the file's seeds, so ASHA
stops one seed of a point at a rung while another seed of it goes on, and the point's objective, the mean over
its seeds, then mixes budgets (the DoorKey search, search_doorkey.md: the preset's point had one seed stopped at
100k and one run to 300k).
``PointASHA`` keeps ASHA's rungs and cutoff but records a point at a rung only when every seed of it has
reached the rung; the mean of their objectives there is compared with the earlier points' means at that rung,
and a point below the cutoff has every seed still running stopped. A seed that reaches a rung before the
others goes on meanwhile: it is judged with them.

Tune saves no scheduler's state with the experiment, so a resumed search would judge its points against
empty rungs; ``PointASHAState``, a callback (whose state Tune does save, beside the trials'), keeps it.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np
from ray.tune import Callback
from ray.tune.schedulers import FIFOScheduler, TrialScheduler

from soc_rllib.experiments.planning import asha_rungs
from soc_rllib.experiments.trials import REPEAT_INDEX

SEED_KEYS = ("seed", REPEAT_INDEX)
"""What tells the trials of one point apart: a grid's seed axis, or the repeat index Tune's ``Repeater`` sets."""


def point_of(config: Mapping[str, Any]) -> str:
    """The point a trial's config samples, as sorted JSON of everything but its seed."""
    return json.dumps(
        {key: value for key, value in config.items() if key not in SEED_KEYS}, sort_keys=True, default=str
    )


def finite_mean(values: Iterable[float | None]) -> float:
    """A point's objective over its seeds: the mean of the finite values, NaN if none (a point ASHA cuts)."""
    finite = [value for value in values if value is not None and math.isfinite(value)]
    return float(np.mean(finite)) if finite else float("nan")


class PointASHA(FIFOScheduler):
    """Asynchronous successive halving over points, each point the mean of its ``seeds_per_point`` trials.

    ``earlier`` gives, per rung, the means of points judged before this run (carried over from an earlier one),
    so that a continued search cuts against them rather than against empty rungs. The metric and mode come
    from the TuneConfig, as for Ray's schedulers.
    """

    def __init__(
        self,
        time_attr: str,
        max_t: int,
        grace_period: int,
        reduction_factor: float,
        seeds_per_point: int,
        earlier: Mapping[int, list[float]] | None = None,
    ):
        if not 0 < grace_period <= max_t:
            raise ValueError(f"grace_period must be in (0, max_t={max_t}], got {grace_period}")
        if reduction_factor <= 1:
            raise ValueError(f"reduction_factor must exceed 1, got {reduction_factor}")
        if seeds_per_point < 1:
            raise ValueError(f"seeds_per_point must be at least 1, got {seeds_per_point}")
        super().__init__()
        self._time_attr = time_attr
        self._max_t = max_t
        self._reduction_factor = reduction_factor
        self._seeds_per_point = seeds_per_point
        self._mode: str | None = None
        self._rungs = asha_rungs(grace_period, reduction_factor, max_t)
        self._judged: dict[int, list[float]] = {rung: list((earlier or {}).get(rung, [])) for rung in self._rungs}
        self._waiting: dict[tuple[str, int], dict[str, float]] = {}  # (point, rung) -> trial id -> value
        self._stopped_points: set[str] = set()

    def set_search_properties(self, metric: str | None, mode: str | None, **spec) -> bool:
        if (self._metric and metric) or (self._mode and mode):
            return False
        self._metric = metric or self._metric
        self._mode = mode or self._mode
        return True

    def on_trial_add(self, tune_controller, trial) -> None:
        if self._metric is None or self._mode not in ("min", "max"):
            raise ValueError("PointASHA needs the TuneConfig's metric and mode ('min' or 'max')")

    def on_trial_result(self, tune_controller, trial, result: dict) -> str:
        if self._time_attr not in result or self._metric not in result:
            return TrialScheduler.CONTINUE
        if result[self._time_attr] >= self._max_t:
            return TrialScheduler.STOP
        point = self._record_reached(trial, result)
        return TrialScheduler.STOP if point in self._stopped_points else TrialScheduler.CONTINUE

    def on_trial_complete(self, tune_controller, trial, result: dict) -> None:
        if self._time_attr in result and self._metric in result:
            self._record_reached(trial, result)

    def _record_reached(self, trial, result: dict) -> str:
        """Record the trial at each rung its result has reached; its point.

        With one seed a point, each trial is a point of its own: a random search draws every seed's values anew,
        and two trials that draw the same values from a discrete space are two samples, not one point.
        """
        point = point_of(trial.config) if self._seeds_per_point > 1 else trial.trial_id
        for rung in self._rungs:
            if result[self._time_attr] >= rung:
                self._record(point, rung, trial.trial_id, result[self._metric])
        return point

    def _record(self, point: str, rung: int, trial_id: str, value: float) -> None:
        """The trial's value at ``rung`` (its first there); once every seed of the point has one, judge the point."""
        waiting = self._waiting.setdefault((point, rung), {})
        if trial_id in waiting or len(waiting) == self._seeds_per_point:
            return
        waiting[trial_id] = value
        if len(waiting) < self._seeds_per_point:
            return
        mean = finite_mean(waiting.values())
        cutoff = self.cutoff(rung)
        if cutoff is not None and not self._sign * mean >= self._sign * cutoff:  # no finite value: cut too
            self._stopped_points.add(point)
        self._judged[rung].append(mean)

    @property
    def _sign(self) -> float:
        return 1.0 if self._mode == "max" else -1.0

    def cutoff(self, rung: int) -> float | None:
        """ASHA's cutoff: the value a point must reach at ``rung`` to be among the top 1/factor judged there."""
        judged = self._sign * np.asarray(self._judged[rung], dtype=float)
        if np.isnan(judged).all():
            return None
        return self._sign * float(np.nanpercentile(judged, (1 - 1 / self._reduction_factor) * 100))

    def state(self) -> dict[str, Any]:
        """What a resumed search needs to judge as this one would: the rungs, the half-judged points, the cut."""
        return {"judged": self._judged, "waiting": self._waiting, "stopped_points": self._stopped_points}

    def load_state(self, state: Mapping[str, Any]) -> None:
        """Take over a saved :meth:`state`, which holds the carried points' means too (they entered its rungs)."""
        if sorted(state["judged"]) != self._rungs:
            raise ValueError(f"saved rungs {sorted(state['judged'])} are not this scheduler's {self._rungs}")
        self._judged = {rung: list(values) for rung, values in state["judged"].items()}
        self._waiting = {key: dict(values) for key, values in state["waiting"].items()}
        self._stopped_points = set(state["stopped_points"])

    def debug_string(self) -> str:
        rungs_text = " | ".join(f"{rung:,}: {len(self._judged[rung])} point(s)" for rung in self._rungs)
        return f"Using PointASHA ({self._seeds_per_point} seed(s) a point): {len(self._stopped_points)} stopped; {rungs_text}"


class PointASHAState(Callback):
    """Saves a :class:`PointASHA`'s state with Tune's experiment state and gives it back on a resume.

    Tune pickles the TuneConfig and the RunConfig together, so after ``Tuner.restore`` this callback still
    holds the scheduler the restored run judges with.
    """

    def __init__(self, scheduler: PointASHA):
        self.scheduler = scheduler

    def get_state(self) -> dict[str, Any]:
        return {"point_asha": self.scheduler.state()}

    def set_state(self, state: dict[str, Any]) -> None:
        self.scheduler.load_state(state["point_asha"])
