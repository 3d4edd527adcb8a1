"""The numbers of a report: runs grouped by (environment, algorithm), V and AUC over their complete seeds."""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

from soc_rllib.experiments import metrics
from soc_rllib.experiments.report.loading import (
    COMPLETE,
    NO_RESULTS,
    PARTIAL,
    Experiment,
    TrialRun,
    algorithm_of,
    environment_of,
)

METRIC_V = "V"
METRIC_AUC = "AUC"
METRIC_AUC_RAW = "AUC_raw"
METRICS = (METRIC_V, METRIC_AUC, METRIC_AUC_RAW)
"""Metric names in ``report.csv``: V, normalised AUC (return units), raw AUC (return x 1,000 env steps)."""


def unique_in_order(labels: Iterable[str]) -> list[str]:
    return list(dict.fromkeys(labels))


def run_metric(run: TrialRun, metric: str, budget: float) -> float:
    """V, normalised AUC or raw AUC of one run's evaluation curve over the budget (NaN without a finite point)."""
    if metric == METRIC_V:
        return metrics.final_return(run.env_steps, run.eval_return)
    if metric == METRIC_AUC:
        return metrics.auc_normalised(run.env_steps, run.eval_return, budget)
    if metric == METRIC_AUC_RAW:
        return metrics.auc_raw(run.env_steps, run.eval_return, budget)
    raise ValueError(f"unknown metric {metric!r}; expected one of {METRICS}")


def _seeds(seeds: Iterable[Any]) -> str:
    seeds = [str(seed) for seed in seeds]
    return ("seed " if len(seeds) == 1 else "seeds ") + ", ".join(seeds)


@dataclass(frozen=True)
class GroupSummary:
    """One (environment, algorithm) cell group: its runs and seed counts."""

    environment: str
    algorithm: str
    runs: tuple[TrialRun, ...]
    missing: tuple[dict[str, Any], ...]
    budget_env_steps: float

    def _with(self, status: str) -> list[TrialRun]:
        return [run for run in self.runs if run.status(self.budget_env_steps) == status]

    @property
    def complete(self) -> list[TrialRun]:
        return self._with(COMPLETE)

    @property
    def partial(self) -> list[TrialRun]:
        return self._with(PARTIAL)

    @property
    def no_results(self) -> list[TrialRun]:
        return self._with(NO_RESULTS)

    @property
    def n_planned(self) -> int:
        return len(self.runs) + len(self.missing)

    def samples(self, metric: str) -> list[float]:
        """Per complete seed: V, normalised AUC or raw AUC (NaN where the curve has no finite point)."""
        return [run_metric(run, metric, self.budget_env_steps) for run in self.complete]

    @property
    def best(self) -> TrialRun | None:
        """The complete run with the highest V (the first of a tie), None when no complete run has a V."""
        scored = [(run_metric(run, METRIC_V, self.budget_env_steps), run) for run in self.complete]
        scored = [(v, run) for v, run in scored if math.isfinite(v)]
        return max(scored, key=lambda pair: pair[0])[1] if scored else None

    def status_line(self) -> str:
        """E.g. ``SOC on DoorKey: 8/10 seeds complete, 1 partial (seed 3 at 60,000 env steps), 1 missing (seed 7)``."""
        parts = [f"{len(self.complete)}/{self.n_planned} seeds complete"]
        partial = self.partial
        if partial:
            where = ", ".join(f"seed {run.seed} at {run.last_env_steps:,.0f} env steps" for run in partial)
            parts.append(f"{len(partial)} partial ({where})")
        empty = self.no_results
        if empty:
            parts.append(f"{len(empty)} without results ({_seeds(run.seed for run in empty)})")
        if self.missing:
            parts.append(f"{len(self.missing)} missing ({_seeds(trial.get('seed') for trial in self.missing)})")
        return f"{self.algorithm} on {self.environment}: " + ", ".join(parts)


@dataclass(frozen=True)
class MetricRow:
    """One line of ``report.csv``: a metric of one algorithm in one environment over complete seeds."""

    environment: str
    algorithm: str
    metric: str
    mean: float
    std: float
    n: int
    n_planned: int
    bold: bool


def summarise(experiment: Experiment) -> tuple[list[str], list[str], list[GroupSummary]]:
    """(environments, algorithms, groups) in first-seen order (planned trials first, then runs)."""
    trials = [*experiment.planned, *(run.trial for run in experiment.runs)]
    environments = unique_in_order(environment_of(t) for t in trials)
    algorithms = unique_in_order(algorithm_of(t) for t in trials)
    groups = []
    for environment in environments:
        for algorithm in algorithms:
            runs = tuple(r for r in experiment.runs if (r.environment, r.algorithm) == (environment, algorithm))
            missing = tuple(
                t for t in experiment.missing if (environment_of(t), algorithm_of(t)) == (environment, algorithm)
            )
            if runs or missing:
                groups.append(GroupSummary(environment, algorithm, runs, missing, experiment.budget_env_steps))
    return environments, algorithms, groups


def metric_rows(groups: Sequence[GroupSummary]) -> list[MetricRow]:
    """Mean ± std (ddof=1) per group and metric over complete seeds, bold by Welch's test per column."""
    rows = []
    for environment in unique_in_order(g.environment for g in groups):
        column = [g for g in groups if g.environment == environment]
        for metric in METRICS:
            samples = {g.algorithm: g.samples(metric) for g in column}
            winner = metrics.bold_winner(samples)
            for g in column:
                mean, std, n = metrics.mean_std(samples[g.algorithm])
                rows.append(
                    MetricRow(environment, g.algorithm, metric, mean, std, n, g.n_planned, g.algorithm == winner)
                )
    return rows
