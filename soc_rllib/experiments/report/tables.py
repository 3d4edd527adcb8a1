"""The report's text files: ``report.md`` (Table 5.6-style tables, seed counts, best trials), ``report.csv``
(long format) and ``trials.csv`` (one row per run)."""

from __future__ import annotations

import csv
import math
from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np

from soc_rllib.experiments import result_keys as keys
from soc_rllib.experiments.report.figures import CURVE_POINTS
from soc_rllib.experiments.report.loading import COMPLETE, SPEC_FILE, Experiment
from soc_rllib.experiments.report.summary import (
    METRIC_AUC,
    METRIC_AUC_RAW,
    METRIC_V,
    METRICS,
    GroupSummary,
    MetricRow,
    run_metric,
    unique_in_order,
)


def evaluation_mode(explore: bool | None) -> str:
    """How the evaluation episodes acted: ``evaluation.explore`` of the experiment file."""
    if explore is None:
        return "mode not recorded (an experiment written before evaluation.explore existed: sampled)"
    return "sampled actions, options and terminations, as in training" if explore else "greedy (explore=False)"


MARKDOWN_FILE = "report.md"
CSV_FILE = "report.csv"
CSV_COLUMNS = ("environment", "algorithm", "metric", "mean", "std", "n", "n_planned", "bold")
TRIALS_FILE = "trials.csv"
TRIAL_COLUMNS = (
    "trial_key",
    "environment",
    "algorithm",
    "seed",
    "status",
    "env_steps",
    METRIC_V,
    METRIC_AUC,
    METRIC_AUC_RAW,
    "env_steps_per_s",
    "mean_option_duration_steps",
    "wall_clock_s",
    "checkpoint",
)
"""Columns of ``trials.csv``; V and AUC are empty for runs that did not complete."""
MISSING_CELL = "—"


# ----------------------------------------------------------------------------- markdown


def _decimals(values: Iterable[float]) -> int:
    """Decimals for a column: two below 10 (as Table 5.6's V), else about two significant digits; at most 4."""
    finite = [abs(v) for v in values if math.isfinite(v) and v != 0]
    if not finite:
        return 2
    largest = max(finite)
    return int(min(4, max(1 - math.floor(math.log10(largest)), 2 if largest < 10 else 0)))


def format_mean_std(values: Sequence[float], fmt: str = ".2f") -> str:
    """``mean ± sample std`` of the finite values in format ``fmt``; the value alone for one, ``—`` for none."""
    finite = [float(value) for value in values if math.isfinite(value)]
    if not finite:
        return MISSING_CELL
    if len(finite) == 1:
        return format(finite[0], fmt)
    return f"{format(np.mean(finite), fmt)} ± {format(np.std(finite, ddof=1), fmt)}"


def format_cell(row: MetricRow | None, decimals: int = 2) -> str:
    """``mean ± std`` (bold when significant), ``mean (n=1)`` for one seed, ``—`` for none."""
    if row is None or row.n == 0 or not math.isfinite(row.mean):
        return MISSING_CELL
    text = f"{row.mean:.{decimals}f}"
    text += f" ± {row.std:.{decimals}f}" if math.isfinite(row.std) else f" (n={row.n})"
    return f"**{text}**" if row.bold else text


def _escape(label: str) -> str:
    return label.replace("|", "\\|")


def format_table(
    rows: Sequence[MetricRow],
    metrics_shown: Sequence[tuple[str, str]] = ((METRIC_V, "V"), (METRIC_AUC, "AUC")),
    environments: Sequence[str] | None = None,
    algorithms: Sequence[str] | None = None,
) -> str:
    """A markdown table: one row per algorithm, per environment one column per metric.

    ``metrics_shown`` pairs a metric name of ``rows`` with its column title. Cells
    without data read ``—``; the decimals are chosen per column.
    """
    environments = list(environments) if environments is not None else unique_in_order(r.environment for r in rows)
    algorithms = list(algorithms) if algorithms is not None else unique_in_order(r.algorithm for r in rows)
    lookup = {(r.environment, r.algorithm, r.metric): r for r in rows}
    columns = [(env, metric, title) for env in environments for metric, title in metrics_shown]
    decimals = {
        (env, metric): _decimals(lookup[(env, a, metric)].mean for a in algorithms if (env, a, metric) in lookup)
        for env, metric, _ in columns
    }
    lines = [
        "| | " + " | ".join(f"{_escape(env)} {title}" for env, _, title in columns) + " |",
        "|---|" + "---|" * len(columns),
    ]
    for algorithm in algorithms:
        cells = [
            format_cell(lookup.get((env, algorithm, metric)), decimals[(env, metric)]) for env, metric, _ in columns
        ]
        lines.append(f"| {_escape(algorithm)} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _definitions(budget: float) -> str:
    paragraphs = [
        (
            "Every cell is mean ± sample standard deviation (ddof=1) over the complete seeds "
            f"(a run is complete when it sampled at least the budget B = {budget:,.0f} env steps); "
            "`(n=1)` marks a single complete seed, `—` none."
        ),
        "",
        (
            "- **V**: the evaluation return (mean return of the evaluation episodes) at the last evaluation "
            "point of a run, in return units; evaluation points whose return is NaN are dropped."
        ),
        (
            "- **AUC**: the evaluation curve r(s) over env steps s in [0, B] is the linear interpolation "
            "between the evaluation points (s_i, r_i), held at r_1 before the first point and at the last "
            "value after the last point up to B; NaN points are dropped. "
            "**Normalised AUC** = (1/B) ∫_0^B r(s) ds, the mean of the curve, in return units (the `AUC` "
            "columns of the first table). **Raw AUC** = (1/1000) ∫_0^B r(s) ds, in units of "
            "return × 1,000 env steps (second table)."
        ),
        (
            "- **Bold**: the highest mean of a column, when that algorithm has at least 2 complete seeds and "
            "Welch's two-sided t-test (unequal variances) against every other algorithm with at least 2 "
            "complete seeds gives p < 0.05 (at least one such comparison is required). A tie for the "
            "highest mean is not bold. Two constant samples count as significantly different when their "
            "values differ and as tied when they are equal."
        ),
        (
            "- Learning curves (`curves_*.png`): the mean over seeds of the curves resampled to "
            f"{CURVE_POINTS} points on [0, B], each seed's curve faint beneath it; partial runs contribute up to "
            "the env steps they reached."
        ),
        (
            "- **Best trial**: the complete run of a group with the highest V. "
            f"`{TRIALS_FILE}` lists every run: V and AUC (complete runs only), env steps/s (the mean of the "
            "run's per-interval training throughput, evaluation excluded), the mean option duration in steps "
            "at its last report (SOC, OC, SAC), its wall-clock seconds (Tune's `time_total_s`) and its latest "
            "checkpoint."
        ),
    ]
    return "\n".join(paragraphs)


def _best_table(experiment: Experiment, groups: Sequence[GroupSummary]) -> str:
    """Per (environment, algorithm): the complete run with the highest V and its latest checkpoint."""
    lines = ["| environment | algorithm | seed | V | checkpoint |", "|---|---|---|---|---|"]
    for g in groups:
        best = g.best
        if best is None:
            lines.append(f"| {_escape(g.environment)} | {_escape(g.algorithm)} | {MISSING_CELL} | {MISSING_CELL} | |")
            continue
        value = run_metric(best, METRIC_V, g.budget_env_steps)
        checkpoint = f"`{experiment.where(best.checkpoint)}`" if best.checkpoint else "no checkpoint kept"
        lines.append(
            f"| {_escape(g.environment)} | {_escape(g.algorithm)} | {best.seed} | {value:.3f} | {checkpoint} |"
        )
    return "\n".join(lines)


def _seed_lines(groups: Sequence[GroupSummary]) -> list[str]:
    """The groups short of complete seeds, or that all are complete."""
    incomplete = [g for g in groups if len(g.complete) < g.n_planned]
    if incomplete:
        return [f"- {g.status_line()}" for g in incomplete]
    return [f"- All {sum(g.n_planned for g in groups)} planned trials are complete."]


def _notes(experiment: Experiment) -> list[str]:
    """What loading the experiment skipped or added."""
    notes = []
    if experiment.malformed_lines:
        notes.append(f"{experiment.malformed_lines} malformed result line(s) skipped.")
    if experiment.duplicate_dirs:
        notes.append(
            f"{len(experiment.duplicate_dirs)} duplicate trial director(y/ies) of restarted trials ignored "
            "(the one with the most env steps is used)."
        )
    if experiment.ignored_dirs:
        notes.append(f"{len(experiment.ignored_dirs)} director(y/ies) with an unreadable params.json ignored.")
    if experiment.unplanned_runs:
        notes.append(f"{experiment.unplanned_runs} run(s) not listed in {SPEC_FILE} included.")
    return notes


def markdown(
    experiment: Experiment,
    rows: Sequence[MetricRow],
    groups: Sequence[GroupSummary],
    environments: Sequence[str],
    algorithms: Sequence[str],
    figures: Sequence[Path],
) -> str:
    """The text of ``report.md``."""
    n_planned = sum(g.n_planned for g in groups)
    n_complete = sum(len(g.complete) for g in groups)
    out = [
        f"# {experiment.name}",
        "",
        f"Budget: {experiment.budget_env_steps:,.0f} env steps. {n_complete}/{n_planned} planned trials complete.",
        "",
        f"Evaluation: {evaluation_mode(experiment.eval_explore)}.",
        "",
        "## V and normalised AUC (return units)",
        "",
        format_table(rows, ((METRIC_V, "V"), (METRIC_AUC, "AUC")), environments, algorithms),
        "",
        "## Raw AUC (return × 1,000 env steps)",
        "",
        format_table(rows, ((METRIC_AUC_RAW, "AUC raw"),), environments, algorithms),
        "",
        "## Seeds",
        "",
        *_seed_lines(groups),
    ]
    notes = _notes(experiment)
    if notes:
        out.extend(["", *(f"- {note}" for note in notes)])
    out.extend(["", "## Best trial per group", "", _best_table(experiment, groups)])
    out.extend(["", "## Definitions", "", _definitions(experiment.budget_env_steps)])
    if figures:
        out.extend(["", "## Figures", "", *(f"- `{path.name}`" for path in figures)])
    return "\n".join(out) + "\n"


# ----------------------------------------------------------------------------- CSV


def _csv_number(value: float) -> str:
    return repr(float(value)) if math.isfinite(value) else ""


def write_csv(rows: Sequence[MetricRow], path: Path) -> Path:
    """Long format, one line per (environment, algorithm, metric); NaN as an empty field."""
    with path.open("w", newline="", encoding="utf-8") as handle:
        writer = csv.writer(handle)
        writer.writerow(CSV_COLUMNS)
        for r in rows:
            writer.writerow(
                [
                    r.environment,
                    r.algorithm,
                    r.metric,
                    _csv_number(r.mean),
                    _csv_number(r.std),
                    r.n,
                    r.n_planned,
                    "true" if r.bold else "false",
                ]
            )
    return path


def write_trials_csv(experiment: Experiment, groups: Sequence[GroupSummary], path: Path) -> Path:
    """One line per run (``TRIAL_COLUMNS``); NaN and what a run does not have as empty fields."""
    with path.open("w", newline="", encoding="utf-8") as handle:
        writer = csv.writer(handle)
        writer.writerow(TRIAL_COLUMNS)
        for g in groups:
            for run in g.runs:
                status = run.status(g.budget_env_steps)
                scores = [
                    _csv_number(run_metric(run, metric, g.budget_env_steps)) if status == COMPLETE else ""
                    for metric in METRICS
                ]
                writer.writerow(
                    [
                        run.trial_key,
                        g.environment,
                        g.algorithm,
                        run.seed,
                        status,
                        int(run.last_env_steps) if run.env_steps.size else "",
                        *scores,
                        _csv_number(run.env_steps_per_s),
                        _csv_number(run.last(keys.MEAN_OPTION_DURATION)),
                        _csv_number(run.last(keys.WALL_CLOCK_S)),
                        experiment.where(run.checkpoint) if run.checkpoint else "",
                    ]
                )
    return path
