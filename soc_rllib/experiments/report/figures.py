"""The report's figures: learning curves per environment and, on request, normalised AUC against an env_config key.

Drawn on Agg canvases of their own (``soc_rllib.analysis.figures.agg_figure``):
no pyplot, and the backend of the process (a notebook's) is left alone.
"""

from __future__ import annotations

import json
import math
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.ticker import EngFormatter

from soc_rllib.analysis.figures import agg_figure, categorical_color
from soc_rllib.experiments import metrics
from soc_rllib.experiments.report.loading import COMPLETE, NO_RESULTS, Experiment, as_number, environment_of
from soc_rllib.experiments.report.summary import METRIC_AUC, GroupSummary, unique_in_order
from soc_rllib.experiments.storage import safe_label

CURVE_POINTS = 201
"""Number of grid points on [0, budget] that the learning curves are resampled to."""
DPI = 120


def _colours(algorithms: Sequence[str]) -> dict[str, Any]:
    return {algorithm: categorical_color(i) for i, algorithm in enumerate(algorithms)}


def _finish(fig, ax, path: Path, legend: str | None) -> None:
    """The common end of every report figure: grid, the legend titled ``legend`` (None: no legend), saved PNG."""
    ax.grid(True, alpha=0.3)
    if legend:
        ax.legend(loc="best", fontsize="small", title=legend, title_fontsize="small")
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)


def _resampled_curves(group: GroupSummary, grid: np.ndarray, budget: float) -> list[np.ndarray]:
    """The group's curves on ``grid``: complete runs held to the budget, partial ones NaN past where they got."""
    curves = []
    for run in group.runs:
        status = run.status(budget)
        if status == NO_RESULTS:
            continue
        reached = budget if status == COMPLETE else run.last_env_steps
        curve = metrics.resample_curve(run.env_steps, run.eval_return, grid, reached)
        if np.isfinite(curve).any():
            curves.append(curve)
    return curves


def _mean(curves: Sequence[np.ndarray]) -> np.ndarray:
    """Per grid point, the mean over the curves reaching it."""
    with warnings.catch_warnings():
        # Past the end of every partial run a point may have no value: NaN is the answer there.
        warnings.simplefilter("ignore", RuntimeWarning)
        return np.nanmean(curves, axis=0)


def plot_curves(
    environment: str, groups: Sequence[GroupSummary], algorithms: Sequence[str], budget: float, path: Path
) -> Path:
    """Saves :func:`curves_figure` to ``path``."""
    fig, ax, drawn = curves_figure(environment, groups, algorithms, budget)
    _finish(fig, ax, path, legend="mean over seeds (faint: each seed)" if drawn else None)
    return path


def curves_figure(environment: str, groups: Sequence[GroupSummary], algorithms: Sequence[str], budget: float):
    """Evaluation return over env steps for one environment: per algorithm its mean, each seed's curve faint beneath.

    Every line stays within the returns the runs reached (a std band over a few seeds runs past them).
    Returns (figure, axes, number of algorithms drawn).
    """
    grid = np.linspace(0.0, budget, CURVE_POINTS)
    colours = _colours(algorithms)
    fig = agg_figure(figsize=(7.0, 4.5), layout=None)
    ax = fig.add_subplot()
    drawn = 0
    for g in groups:
        curves = _resampled_curves(g, grid, budget)
        if not curves:
            continue
        colour = colours[g.algorithm]
        for seed_curve in curves:
            ax.plot(grid, seed_curve, color=colour, linewidth=0.8, alpha=0.35)
        n_partial = len(g.partial)
        label = f"{g.algorithm} (n={len(curves)}" + (f", {n_partial} partial)" if n_partial else ")")
        ax.plot(grid, _mean(curves), color=colour, linewidth=2.0, label=label)
        drawn += 1
    if not drawn:
        ax.text(0.5, 0.5, "no evaluation results", transform=ax.transAxes, ha="center", va="center")
    ax.set_xlim(0.0, budget)
    ax.xaxis.set_major_formatter(EngFormatter())
    ax.set_xlabel("env steps")
    ax.set_ylabel("evaluation return")
    ax.set_title(environment)
    return fig, ax, drawn


def _key_value(experiment: Experiment, environment: str, key: str) -> Any:
    for trial in [*(run.trial for run in experiment.runs), *experiment.planned]:
        if environment_of(trial) == environment:
            config = trial.get("env_config") or {}
            if isinstance(config, dict) and key in config:
                return config[key]
    return None


def _x_positions(
    experiment: Experiment, groups: Sequence[GroupSummary], key: str
) -> tuple[dict[str, float], list[float], list[str]]:
    """(x of each environment with ``env_config[key]``, tick positions, tick labels).

    Numeric values are their own positions; other values are placed at 0, 1, ...
    in first-seen order.
    """
    values = {g.environment: _key_value(experiment, g.environment, key) for g in groups}
    values = {env: v for env, v in values.items() if v is not None}
    if all(as_number(v) is not None for v in values.values()):
        ticks = sorted({float(v) for v in values.values()})
        return {env: float(v) for env, v in values.items()}, ticks, [f"{t:g}" for t in ticks]
    distinct = unique_in_order(json.dumps(v, sort_keys=True) for v in values.values())
    index = {text: i for i, text in enumerate(distinct)}
    positions = {env: float(index[json.dumps(v, sort_keys=True)]) for env, v in values.items()}
    return positions, list(range(len(distinct))), [str(json.loads(text)) for text in distinct]


def _auc_points(
    groups: Sequence[GroupSummary], algorithm: str, positions: dict[str, float]
) -> list[tuple[float, float, float, int]]:
    """(x, mean, std or 0 for one seed, n) of ``algorithm``'s normalised AUC, seeds pooled per x."""
    pooled: dict[float, list[float]] = {}
    for g in groups:
        if g.algorithm == algorithm and g.environment in positions:
            pooled.setdefault(positions[g.environment], []).extend(g.samples(METRIC_AUC))
    points = []
    for x, samples in sorted(pooled.items()):
        mean, std, n = metrics.mean_std(samples)
        if n:
            points.append((x, mean, std if math.isfinite(std) else 0.0, n))
    return points


def plot_auc_versus(
    experiment: Experiment, groups: Sequence[GroupSummary], algorithms: Sequence[str], key: str, path: Path
) -> Path:
    """Normalised AUC (mean ± std over complete seeds) against ``env_config[key]``, one line per algorithm.

    Environment columns are grouped by their ``env_config[key]`` value; columns
    sharing a value pool their seeds. Non-numeric values are placed at evenly
    spaced positions in first-seen order.
    """
    positions, ticks, tick_labels = _x_positions(experiment, groups, key)
    colours = _colours(algorithms)
    fig = agg_figure(figsize=(6.0, 4.5), layout=None)
    ax = fig.add_subplot()
    drawn = 0
    for algorithm in algorithms:
        points = _auc_points(groups, algorithm, positions)
        if not points:
            continue
        xs, means, stds, counts = (np.asarray(c) for c in zip(*points, strict=True))
        colour = colours[algorithm]
        ax.errorbar(xs, means, yerr=stds, color=colour, marker="o", capsize=4, linewidth=1.8, label=algorithm)
        ax.fill_between(xs, means - stds, means + stds, color=colour, alpha=0.15, linewidth=0)
        for x, y, n in zip(xs, means, counts, strict=True):
            if n < 2:  # no std to draw: say so rather than show a zero-width bar
                ax.annotate("n=1", (x, y), xytext=(6, -10), textcoords="offset points", color=colour, fontsize=8)
        drawn += 1
    if not drawn:
        ax.text(0.5, 0.5, "no complete trials", transform=ax.transAxes, ha="center", va="center")
    if ticks:
        ax.set_xticks(ticks, tick_labels)
    ax.margins(x=0.1)  # room for the "n=1" notes at the ends
    ax.set_xlabel(key)
    ax.set_ylabel("normalised AUC (mean evaluation return)")
    ax.set_title(f"{experiment.name}: normalised AUC vs {key}")
    _finish(fig, ax, path, legend="mean ± std over seeds" if drawn else None)
    return path


def write_figures(
    experiment: Experiment,
    environments: Sequence[str],
    algorithms: Sequence[str],
    groups: Sequence[GroupSummary],
    target: Path,
) -> list[Path]:
    """``curves_<environment>.png`` per environment (numbered when two labels make one name) and, when the
    experiment names ``auc_versus``, ``auc_vs_<key>.png``."""
    figures: list[Path] = []
    used: set[str] = set()
    for environment in environments:
        stem = f"curves_{safe_label(environment)}"
        name, i = stem, 2
        while name in used:
            name, i = f"{stem}_{i}", i + 1
        used.add(name)
        column = [g for g in groups if g.environment == environment]
        figures.append(
            plot_curves(environment, column, algorithms, experiment.budget_env_steps, target / f"{name}.png")
        )
    if experiment.auc_versus:
        key = str(experiment.auc_versus)
        figures.append(plot_auc_versus(experiment, groups, algorithms, key, target / f"auc_vs_{safe_label(key)}.png"))
    return figures
