"""The report of one experiment: a Table 5.6-style markdown table, a CSV, learning-curve figures.

``build_report(EXP)`` reads an experiment directory written by the runner:

* ``EXP/experiment_spec.json``: ``{"name", "budget_env_steps", "auc_versus",
  "trials": [TRIAL, ...]}`` listing every planned trial (``trial_key``,
  ``algorithm`` and ``environment`` labels, ``env``, ``env_config``, ``seed``,
  ``hyperparameters``);
* one Tune trial directory per run anywhere below ``EXP`` with ``params.json``
  (the trial's Tune config: its grid axes ``algorithm``, ``environment``, the
  grid keys and ``seed`` name its TRIAL, see ``spec.trial_key_of``; sampled
  ``search`` values make a row of their own) and ``result.json`` (JSON Lines,
  one evaluation point per line with the keys of ``result_keys``: ``env_steps``,
  ``eval_return``, ``throughput/env_steps_per_s``, ...), and the trial's
  ``checkpoint_*`` directories.

Runs are grouped by their label pair (algorithm, environment); a restarted
trial (several directories with the same trial key and labels) counts once,
with the directory that reached the most env steps. A run is *complete* when
its last ``env_steps`` >= the budget, *partial* when it reported but stopped
short, *without results* when its ``result.json`` is absent or holds no valid
line; a planned trial with no directory is *missing*. Malformed lines are
skipped and counted, directories without a readable ``params.json`` ignored.

V and AUC (see ``soc_rllib.experiments.metrics`` for the exact definitions
and units) are taken over the complete runs only, as mean ± sample std
(``ddof=1``); learning curves include partial runs up to where they got.

The best trial of a group is its complete run with the highest V (the last
evaluation return: Tune's ``metric``/``mode`` of the runner), named with its
latest checkpoint.

Outputs, in the experiment directory or ``out_dir``: ``report.md``,
``report.csv`` (long format), ``trials.csv`` (one row per run: V, AUC, env
steps/s, option duration, wall-clock, checkpoint), ``curves_<environment>.png``
per environment and, when the spec names ``auc_versus``, ``auc_vs_<key>.png``.
"""

from __future__ import annotations

import csv
import json
import math
import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from soc_rllib.experiments import metrics, storage
from soc_rllib.experiments import result_keys as keys
from soc_rllib.experiments.spec import algorithm_label, evaluation_mode, trial_key_of

SPEC_FILE = "experiment_spec.json"
PARAMS_FILE = "params.json"
RESULT_FILE = "result.json"

METRIC_V = "V"
METRIC_AUC = "AUC"
METRIC_AUC_RAW = "AUC_raw"
METRICS = (METRIC_V, METRIC_AUC, METRIC_AUC_RAW)
"""Metric names in ``report.csv``: V, normalised AUC (return units), raw AUC (return x 1,000 env steps)."""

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
CHECKPOINT_GLOB = "checkpoint_*"
MISSING_CELL = "—"
CURVE_POINTS = 201
"""Number of grid points on [0, budget] that the learning curves are resampled to."""

COMPLETE, PARTIAL, NO_RESULTS = "complete", "partial", "no results"


# ----------------------------------------------------------------------------- loading


@dataclass(frozen=True)
class TrialRun:
    """One Tune trial directory: its TRIAL dict, its evaluation points (env steps, return units), its results."""

    trial: dict[str, Any]
    directory: Path
    env_steps: np.ndarray
    eval_return: np.ndarray
    malformed_lines: int = 0
    records: tuple[dict[str, Any], ...] = ()

    @property
    def trial_key(self) -> str:
        return str(self.trial.get("trial_key", self.directory.name))

    @property
    def algorithm(self) -> str:
        return str(self.trial.get("algorithm", "?"))

    @property
    def environment(self) -> str:
        return str(self.trial.get("environment", self.trial.get("env", "?")))

    @property
    def seed(self) -> Any:
        return self.trial.get("seed")

    @property
    def last_env_steps(self) -> float:
        """The most env steps any report of this run recorded; NaN when it never reported."""
        return float(np.max(self.env_steps)) if self.env_steps.size else float("nan")

    def status(self, budget_env_steps: float) -> str:
        if not self.env_steps.size:
            return NO_RESULTS
        return COMPLETE if self.last_env_steps >= budget_env_steps else PARTIAL

    def _series(self, key: str) -> np.ndarray:
        values = [_number(record.get(key)) for record in self.records]
        finite = np.asarray([v for v in values if v is not None], dtype=float)
        return finite[np.isfinite(finite)]

    @property
    def env_steps_per_s(self) -> float:
        """Mean of the run's per-interval training throughput (env steps/s); NaN without one."""
        series = self._series(keys.ENV_STEPS_PER_S)
        return float(series.mean()) if series.size else float("nan")

    def last(self, key: str) -> float:
        """The last finite value of ``key`` in the run's results, NaN without one."""
        series = self._series(key)
        return float(series[-1]) if series.size else float("nan")

    @property
    def checkpoint(self) -> Path | None:
        """The run's latest checkpoint directory (Tune numbers them in order), if it kept one."""
        found = sorted(path for path in self.directory.glob(CHECKPOINT_GLOB) if path.is_dir())
        return found[-1] if found else None


@dataclass
class Experiment:
    """Everything read from an experiment directory."""

    directory: Path
    name: str
    budget_env_steps: float
    auc_versus: str | None
    planned: list[dict[str, Any]]
    runs: list[TrialRun]
    missing: list[dict[str, Any]]
    malformed_lines: int = 0
    ignored_dirs: list[Path] = field(default_factory=list)
    duplicate_dirs: list[Path] = field(default_factory=list)
    unplanned_runs: int = 0
    eval_explore: bool | None = None
    location: str | None = None
    """Where the experiment lives when ``directory`` is a local copy of it (a URI, its query left out)."""

    def where(self, path: Path) -> str:
        """``path`` (below ``directory``) as the user reaches it: in ``location`` when there is one."""
        return storage.join(self.location, path.relative_to(self.directory).as_posix()) if self.location else str(path)


def _number(value: Any) -> float | None:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return None
    return float(value)


def read_results(path: Path) -> tuple[list[dict[str, Any]], int]:
    """(the valid results, malformed line count) of one ``result.json``.

    A line is malformed when it is not a JSON object with a finite numeric
    ``env_steps``. Blank lines are skipped silently; an absent file gives no results.
    """
    records: list[dict[str, Any]] = []
    malformed = 0
    if not path.is_file():
        return records, 0
    with path.open("r", encoding="utf-8", errors="replace") as handle:
        for line in handle:
            if not line.strip():
                continue
            try:
                record = json.loads(line)
            except ValueError:
                malformed += 1
                continue
            step = _number(record.get(keys.ENV_STEPS)) if isinstance(record, dict) else None
            if step is None or not math.isfinite(step):
                malformed += 1
                continue
            records.append(record)
    return records, malformed


def _curve(records: Sequence[dict[str, Any]]) -> tuple[np.ndarray, np.ndarray]:
    """(env steps, eval return) of the results; an absent or non-numeric ``eval_return`` reads as NaN."""
    steps = [float(record[keys.ENV_STEPS]) for record in records]
    returns = [_number(record.get(keys.EVAL_RETURN)) for record in records]
    return (
        np.asarray(steps, dtype=float),
        np.asarray([float("nan") if value is None else value for value in returns], dtype=float),
    )


def _read_run(directory: Path, planned: Mapping[str, dict[str, Any]]) -> TrialRun | None:
    """A trial directory's run; its TRIAL dict is the planned one its ``params.json`` axes name."""
    try:
        params = json.loads((directory / PARAMS_FILE).read_text(encoding="utf-8"))
        key = trial_key_of(params)
    except (OSError, ValueError, KeyError, TypeError):
        return None
    trial = planned.get(key) or {
        "trial_key": key,
        "algorithm": params["algorithm"],
        "environment": params["environment"],
        "seed": params["seed"],
    }
    if params.get("search"):  # each random-search sample is a row of its own
        trial = {**trial, "algorithm": algorithm_label(trial["algorithm"], params["search"])}
    records, malformed = read_results(directory / RESULT_FILE)
    steps, returns = _curve(records)
    return TrialRun(
        trial=trial,
        directory=directory,
        env_steps=steps,
        eval_return=returns,
        malformed_lines=malformed,
        records=tuple(records),
    )


def _group_key(trial: dict[str, Any]) -> tuple[str, str, str]:
    return (
        str(trial.get("trial_key")),
        str(trial.get("algorithm", "?")),
        str(trial.get("environment", trial.get("env", "?"))),
    )


def load_experiment(experiment_dir: str | Path) -> Experiment:
    """Read ``experiment_spec.json`` and every trial directory below ``experiment_dir``."""
    root = Path(experiment_dir)
    spec_path = root / SPEC_FILE
    if not spec_path.is_file():
        raise FileNotFoundError(f"{spec_path} not found: is {root} an experiment directory written by the runner?")
    spec = json.loads(spec_path.read_text(encoding="utf-8"))
    budget = float(spec["budget_env_steps"])
    planned = [trial for trial in spec.get("trials", []) if isinstance(trial, dict)]
    planned_by_key = {str(trial.get("trial_key")): trial for trial in planned}

    found: dict[tuple[str, str, str], list[TrialRun]] = {}
    ignored: list[Path] = []
    malformed = 0
    for directory in sorted({path.parent for path in root.rglob(PARAMS_FILE)}):
        if directory == root:
            continue
        run = _read_run(directory, planned_by_key)
        if run is None:
            ignored.append(directory)
            continue
        malformed += run.malformed_lines
        found.setdefault(_group_key(run.trial), []).append(run)

    runs: list[TrialRun] = []
    duplicates: list[Path] = []
    for candidates in found.values():
        # The restart that got furthest; then the one with more points; then the first path.
        ranked = sorted(
            candidates,
            key=lambda r: (-(r.last_env_steps if r.env_steps.size else -math.inf), -r.env_steps.size),
        )
        runs.append(ranked[0])
        duplicates.extend(r.directory for r in ranked[1:])

    run_keys = {run.trial_key for run in runs}
    planned_keys = {str(trial.get("trial_key")) for trial in planned}
    missing = [trial for trial in planned if str(trial.get("trial_key")) not in run_keys]
    return Experiment(
        directory=root,
        name=str(spec.get("name", root.name)),
        budget_env_steps=budget,
        auc_versus=spec.get("auc_versus") or None,
        planned=planned,
        eval_explore=spec.get("eval_explore"),
        runs=runs,
        missing=missing,
        malformed_lines=malformed,
        ignored_dirs=ignored,
        duplicate_dirs=duplicates,
        unplanned_runs=sum(run.trial_key not in planned_keys for run in runs),
    )


# ----------------------------------------------------------------------------- summaries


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


@dataclass
class Report:
    """What ``build_report`` made: the markdown text, the CSV rows, the seed counts, the files written."""

    markdown: str
    rows: list[MetricRow]
    groups: list[GroupSummary]
    paths: list[Path | str]
    """The files written (URIs when the report was written back to a URI)."""
    experiment: Experiment

    def row(self, environment: str, algorithm: str, metric: str) -> MetricRow:
        for row in self.rows:
            if (row.environment, row.algorithm, row.metric) == (environment, algorithm, metric):
                return row
        raise KeyError((environment, algorithm, metric))


def _ordered(labels: Iterable[str]) -> list[str]:
    return list(dict.fromkeys(labels))


def summarise(experiment: Experiment) -> tuple[list[str], list[str], list[GroupSummary]]:
    """(environments, algorithms, groups) in first-seen order (planned trials first, then runs)."""
    trials = [*experiment.planned, *(run.trial for run in experiment.runs)]
    environments = _ordered(str(t.get("environment", t.get("env", "?"))) for t in trials)
    algorithms = _ordered(str(t.get("algorithm", "?")) for t in trials)
    groups = []
    for environment in environments:
        for algorithm in algorithms:
            runs = tuple(r for r in experiment.runs if (r.environment, r.algorithm) == (environment, algorithm))
            missing = tuple(
                t
                for t in experiment.missing
                if (str(t.get("environment", t.get("env", "?"))), str(t.get("algorithm", "?")))
                == (environment, algorithm)
            )
            if runs or missing:
                groups.append(GroupSummary(environment, algorithm, runs, missing, experiment.budget_env_steps))
    return environments, algorithms, groups


def metric_rows(groups: Sequence[GroupSummary]) -> list[MetricRow]:
    """Mean ± std (ddof=1) per group and metric over complete seeds, bold by Welch's test per column."""
    rows = []
    for environment in _ordered(g.environment for g in groups):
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


# ----------------------------------------------------------------------------- markdown


def _decimals(values: Iterable[float]) -> int:
    """Decimals for a column: two below 10 (as Table 5.6's V), else about two significant digits; at most 4."""
    finite = [abs(v) for v in values if math.isfinite(v) and v != 0]
    if not finite:
        return 2
    largest = max(finite)
    return int(min(4, max(1 - math.floor(math.log10(largest)), 2 if largest < 10 else 0)))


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
    environments = list(environments) if environments is not None else _ordered(r.environment for r in rows)
    algorithms = list(algorithms) if algorithms is not None else _ordered(r.algorithm for r in rows)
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
            "- Learning curves (`curves_*.png`): mean ± sample std over seeds of the curves resampled to "
            f"{CURVE_POINTS} points on [0, B]; partial runs contribute up to the env steps they reached."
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


def _markdown(experiment: Experiment, rows: list[MetricRow], groups: list[GroupSummary], envs, algs, figures) -> str:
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
        format_table(rows, ((METRIC_V, "V"), (METRIC_AUC, "AUC")), envs, algs),
        "",
        "## Raw AUC (return × 1,000 env steps)",
        "",
        format_table(rows, ((METRIC_AUC_RAW, "AUC raw"),), envs, algs),
        "",
        "## Seeds",
        "",
    ]
    incomplete = [g for g in groups if len(g.complete) < g.n_planned]
    if incomplete:
        out.extend(f"- {g.status_line()}" for g in incomplete)
    else:
        out.append(f"- All {n_planned} planned trials are complete.")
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


# ----------------------------------------------------------------------------- figures


def safe_label(label: str) -> str:
    """A file-name-safe form of a label: runs of other characters than ``A-Za-z0-9._-`` become ``_``."""
    return re.sub(r"[^A-Za-z0-9._-]+", "_", label).strip("_") or "unnamed"


def _nan_mean_std(stack: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per column of ``stack`` (runs x points): mean, std (ddof=1), count of finite values."""
    finite = np.isfinite(stack)
    count = finite.sum(axis=0)
    total = np.where(finite, stack, 0.0).sum(axis=0)
    mean = np.divide(total, count, out=np.full(count.shape, np.nan), where=count > 0)
    squares = np.where(finite, (stack - mean) ** 2, 0.0).sum(axis=0)
    std = np.sqrt(np.divide(squares, count - 1, out=np.full(count.shape, np.nan), where=count > 1))
    return mean, std, count


def _colours(algorithms: Sequence[str]) -> dict[str, Any]:
    import matplotlib

    cmap = matplotlib.colormaps["tab10" if len(algorithms) <= 10 else "tab20"]
    return {a: cmap(i % cmap.N) for i, a in enumerate(algorithms)}


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _finish(fig, ax, path: Path, legend: bool) -> None:
    """The common end of every report figure: grid, legend of the bands, saved PNG."""
    ax.grid(True, alpha=0.3)
    if legend:
        ax.legend(loc="best", fontsize="small", title="mean ± std over seeds", title_fontsize="small")
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def plot_curves(
    environment: str, groups: Sequence[GroupSummary], algorithms: Sequence[str], budget: float, path: Path
) -> Path:
    """Mean ± std evaluation return over env steps, one line and band per algorithm, for one environment."""
    from matplotlib.ticker import EngFormatter

    plt = _pyplot()
    grid = np.linspace(0.0, budget, CURVE_POINTS)
    colours = _colours(algorithms)
    fig, ax = plt.subplots(figsize=(7.0, 4.5))
    try:
        drawn = 0
        for g in groups:
            curves = []
            for run in g.runs:
                status = run.status(budget)
                if status == NO_RESULTS:
                    continue
                reached = budget if status == COMPLETE else run.last_env_steps
                curve = metrics.resample_curve(run.env_steps, run.eval_return, grid, reached)
                if np.isfinite(curve).any():
                    curves.append(curve)
            if not curves:
                continue
            mean, std, _ = _nan_mean_std(np.vstack(curves))
            colour = colours[g.algorithm]
            n_partial = len(g.partial)
            label = f"{g.algorithm} (n={len(curves)}" + (f", {n_partial} partial)" if n_partial else ")")
            ax.plot(grid, mean, color=colour, linewidth=1.8, label=label)
            band = np.isfinite(std)
            ax.fill_between(grid, mean - std, mean + std, where=band, color=colour, alpha=0.2, linewidth=0)
            drawn += 1
        if not drawn:
            ax.text(0.5, 0.5, "no evaluation results", transform=ax.transAxes, ha="center", va="center")
        ax.set_xlim(0.0, budget)
        ax.xaxis.set_major_formatter(EngFormatter())
        ax.set_xlabel("env steps")
        ax.set_ylabel("evaluation return")
        ax.set_title(environment)
        _finish(fig, ax, path, legend=bool(drawn))
    finally:
        plt.close(fig)
    return path


def _key_value(experiment: Experiment, environment: str, key: str) -> Any:
    for trial in [*(run.trial for run in experiment.runs), *experiment.planned]:
        if str(trial.get("environment", trial.get("env", "?"))) == environment:
            config = trial.get("env_config") or {}
            if isinstance(config, dict) and key in config:
                return config[key]
    return None


def plot_auc_versus(
    experiment: Experiment, groups: Sequence[GroupSummary], algorithms: Sequence[str], key: str, path: Path
) -> Path:
    """Normalised AUC (mean ± std over complete seeds) against ``env_config[key]``, one line per algorithm.

    Environment columns are grouped by their ``env_config[key]`` value; columns
    sharing a value pool their seeds. Non-numeric values are placed at evenly
    spaced positions in first-seen order.
    """
    plt = _pyplot()
    values = {g.environment: _key_value(experiment, g.environment, key) for g in groups}
    values = {env: v for env, v in values.items() if v is not None}
    distinct = _ordered(json.dumps(v, sort_keys=True) for v in values.values())
    numeric = all(_number(v) is not None for v in values.values())
    if numeric:
        position = {env: float(v) for env, v in values.items()}
        ticks = sorted({float(v) for v in values.values()})
        tick_labels = [f"{t:g}" for t in ticks]
    else:
        index = {text: i for i, text in enumerate(distinct)}
        position = {env: float(index[json.dumps(v, sort_keys=True)]) for env, v in values.items()}
        ticks = list(range(len(distinct)))
        tick_labels = [str(json.loads(text)) for text in distinct]
    colours = _colours(algorithms)
    fig, ax = plt.subplots(figsize=(6.0, 4.5))
    try:
        drawn = 0
        for algorithm in algorithms:
            pooled: dict[float, list[float]] = {}
            for g in groups:
                if g.algorithm == algorithm and g.environment in position:
                    pooled.setdefault(position[g.environment], []).extend(g.samples(METRIC_AUC))
            points = []
            for x, samples in sorted(pooled.items()):
                mean, std, n = metrics.mean_std(samples)
                if n:
                    points.append((x, mean, std if math.isfinite(std) else 0.0, n))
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
        _finish(fig, ax, path, legend=bool(drawn))
    finally:
        plt.close(fig)
    return path


# ----------------------------------------------------------------------------- entry point


def build_report(experiment_dir: str | Path, out_dir: str | Path | None = None) -> Report:
    """Load an experiment directory, compute V and AUC, write the report files, return a ``Report``.

    Writes ``report.md``, ``report.csv``, ``trials.csv``, ``curves_<environment>.png``
    per environment and, when the spec sets ``auc_versus``, ``auc_vs_<key>.png`` into
    ``out_dir`` (default: the experiment directory; created when missing).
    ``experiment_dir`` may be a URI (``s3://BUCKET/PREFIX/NAME``; see ``storage``):
    the report is built from a local copy of its small files, and written back
    there unless ``out_dir`` is given.
    """
    location = str(experiment_dir)
    if not storage.is_uri(location):
        return _build_report(load_experiment(experiment_dir), out_dir)
    with storage.local_mirror(location, (SPEC_FILE, PARAMS_FILE, RESULT_FILE), CHECKPOINT_GLOB) as mirror:
        experiment = replace(load_experiment(mirror), location=storage.display(location))
        report = _build_report(experiment, out_dir)
        if out_dir is None:
            report = replace(report, paths=storage.upload(report.paths, mirror, location))
    return report


def _build_report(experiment: Experiment, out_dir: str | Path | None) -> Report:
    target = Path(out_dir) if out_dir is not None else experiment.directory
    target.mkdir(parents=True, exist_ok=True)
    environments, algorithms, groups = summarise(experiment)
    rows = metric_rows(groups)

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

    markdown = _markdown(experiment, rows, groups, environments, algorithms, figures)
    md_path = target / "report.md"
    md_path.write_text(markdown, encoding="utf-8")
    csv_path = write_csv(rows, target / "report.csv")
    trials_path = write_trials_csv(experiment, groups, target / TRIALS_FILE)
    return Report(
        markdown=markdown,
        rows=rows,
        groups=groups,
        paths=[md_path, csv_path, trials_path, *figures],
        experiment=experiment,
    )
