"""The reproduction's tables: our runs of the thesis's experiments beside its Table 5.6, from committed files.

The experiments are ``tune_configs/reproduction/*.yaml``. ``run`` runs them with the project's Tune
runner one after another, each resumed where an earlier run left it (or, its Tune storage gone, started
again with the complete trials already committed carried over) and collected when it ends; ``collect``
rebuilds each one's report and keeps its small files (report, curves, every trial's ``params.json``
and ``result.json``; no checkpoints) under ``benchmarks/results/reproduction/<name>/``; ``tables``
writes the generated tables, read from those copies alone, between the markers of
``benchmarks/results/reproduction/README.md`` and of the repository's ``README.md``; ``--check``
rewrites nothing and fails if either would change (``tests/benchmarks/test_reproduction.py``):

    nohup python benchmarks/reproduction.py run --storage results &     # hours; rerun it to resume
    python benchmarks/reproduction.py collect results/reproduction_empty results/reproduction_doorkey
    python benchmarks/reproduction.py tables
    python benchmarks/reproduction.py tables --check
"""

from __future__ import annotations

import argparse
import math
import re
import shutil
import sys
from dataclasses import dataclass
from pathlib import Path

from scipy import stats

from soc_rllib.experiments import result_keys as keys
from soc_rllib.experiments import run_experiment
from soc_rllib.experiments.metrics import ALPHA, welch_p_value
from soc_rllib.experiments.report import (
    METRIC_AUC,
    METRIC_V,
    METRICS,
    SPEC_FILE,
    MetricRow,
    build_report,
    export_small_files,
    format_cell,
    load_experiment,
    metric_rows,
    summarise,
)
from soc_rllib.experiments.report.tables import evaluation_mode
from soc_rllib.experiments.runner import TUNER_STATE_FILE

REPO = Path(__file__).resolve().parents[1]
RESULTS = REPO / "benchmarks" / "results" / "reproduction"
RESULTS_README = RESULTS / "README.md"
TOP_README = REPO / "README.md"
MINIGRID = {
    "reproduction_empty": "Empty-Random-6x6",
    "reproduction_multiroom": "MultiRoom-N2-S4",
    "reproduction_doorkey": "DoorKey-6x6",
}
"""The MiniGrid table's experiments and the column (environment label) each one fills."""
GOAL_COUNTS = (2, 5, 25)
MOVING_BANDITS_AUTHORS = tuple(f"reproduction_mb_authors_{goals}goals" for goals in GOAL_COUNTS)
"""Figs 5-6 and 5-7 on the authors' task (moving_bandits_study.md), one experiment per goal count: each has its
own budget."""
NO_BOTTLENECK = "SOC top_k=4 (no bottleneck)"
"""The causal row: SOC with every option reading every mechanism (top_k = num_mechanisms)."""
AUC_VERSUS_GOALS_FIGURE = "moving_bandits_authors_auc.png"
SHARING = "reproduction_ablation_sharing"
"""Fig. 5-9 at reduced scale: SOC and six choices of what its options share, on DoorKey-6x6."""
SHARING_ROWS = ("SOC", "JointP", "SepV", "SepComm", "JointP+SepV", "SepV+SepComm", "JointP+SepV+SepComm")
THESIS_FIG_5_9_FROM_THE_BOTTOM = {"SepComm": "lowest", "JointP": "second lowest", "SepV": "third lowest"}
"""The thesis's ranking of Fig. 5-9 as its text gives it (the figure's values are not printed); the other rows
rank above these three."""
EXPERIMENTS = (
    *MINIGRID,
    "reproduction_moving_bandits",
    *MOVING_BANDITS_AUTHORS,
    "reproduction_reacher",
    SHARING,
)
ROWS = ("A2C", "OC", "A2C-RIM", "SOC", "PPO-LSTM")
"""The MiniGrid table's rows: the thesis's order, then the PPO-LSTM a user would run instead."""
THESIS_N = 10
THESIS_TABLE_5_6 = {
    # (row, environment): ((V mean, V std), (AUC mean, AUC std)); 10 seeds, the AUC's units not stated.
    ("A2C", "Empty-Random-6x6"): ((0.71, 0.25), (364, 54)),
    ("A2C", "MultiRoom-N2-S4"): ((0.62, 0.26), (104, 27)),
    ("A2C", "DoorKey-6x6"): ((0.04, 0.07), (16, 10)),
    ("OC", "Empty-Random-6x6"): ((0.56, 0.36), (312, 143)),
    ("OC", "MultiRoom-N2-S4"): ((0.40, 0.15), (108, 45)),
    ("OC", "DoorKey-6x6"): ((0.55, 0.44), (252, 217)),
    ("A2C-RIM", "Empty-Random-6x6"): ((0.57, 0.40), (283, 47)),
    ("A2C-RIM", "MultiRoom-N2-S4"): ((0.19, 0.23), (52, 22)),
    ("A2C-RIM", "DoorKey-6x6"): ((0.57, 0.40), (12, 1)),
    ("SOC", "Empty-Random-6x6"): ((0.92, 0.12), (470, 21)),
    ("SOC", "MultiRoom-N2-S4"): ((0.75, 0.06), (200, 27)),
    ("SOC", "DoorKey-6x6"): ((0.87, 0.17), (499, 25)),
}
"""Thesis Table 5.6 as printed (SOC bold in every column)."""
MARKERS = {
    RESULTS_README: ("<!-- reproduction:tables:begin -->", "<!-- reproduction:tables:end -->"),
    TOP_README: ("<!-- reproduction:headline:begin -->", "<!-- reproduction:headline:end -->"),
}
"""Where each file's generated text goes; everything outside the markers is written by hand."""


@dataclass(frozen=True)
class Loaded:
    """One committed experiment: its report rows, groups, planned and complete trial counts, trial seconds."""

    name: str
    rows: dict[tuple[str, str, str], MetricRow]
    samples: dict[tuple[str, str, str], list[float]]
    """Per (environment, row, metric): the value of each complete seed."""
    budget: float
    evaluation: str
    seeds: list
    n_planned: int
    n_complete: int
    trial_seconds: float
    status_lines: list[str]
    figures: list[str]
    """The report's PNGs, relative to ``RESULTS``."""


def load(name: str, results: Path = RESULTS) -> Loaded | None:
    """The committed copy of experiment ``name``; None when it was not collected yet."""
    directory = results / name
    if not directory.is_dir():
        return None
    experiment = load_experiment(directory)
    _, _, groups = summarise(experiment)
    rows = {(row.environment, row.algorithm, row.metric): row for row in metric_rows(groups)}
    runs = [run for group in groups for run in group.runs]
    seconds = [run.last(keys.WALL_CLOCK_S) for run in runs]
    return Loaded(
        name=name,
        rows=rows,
        samples={
            (group.environment, group.algorithm, metric): group.samples(metric)
            for group in groups
            for metric in METRICS
        },
        budget=experiment.budget_env_steps,
        evaluation=evaluation_mode(experiment.eval_explore),
        seeds=sorted({trial.get("seed") for trial in experiment.planned}),
        n_planned=len(experiment.planned),
        n_complete=sum(len(group.complete) for group in groups),
        trial_seconds=sum(s for s in seconds if math.isfinite(s)),
        status_lines=[group.status_line() for group in groups if len(group.complete) < group.n_planned],
        figures=[f"{name}/{png.name}" for png in sorted(directory.glob("*.png"))],
    )


def against_thesis(row: MetricRow | None, thesis: tuple[float, float]) -> str:
    """Ours against the thesis's cell by Welch's test from the summary statistics: 'match', 'above' or 'below'."""
    if row is None or row.n < 2 or not math.isfinite(row.std):
        return "—"
    mean, std = thesis
    p = stats.ttest_ind_from_stats(row.mean, row.std, row.n, mean, std, THESIS_N, equal_var=False).pvalue
    if not math.isfinite(p):  # both spreads zero
        p = 1.0 if row.mean == mean else 0.0
    if p >= ALPHA:
        return f"match (p={p:.2f})"
    return f"{'above' if row.mean > mean else 'below'} (p={p:.3f})"


def _thesis_cell(value: tuple[float, float], decimals: int) -> str:
    return f"{value[0]:.{decimals}f} ± {value[1]:.{decimals}f}"


def soc_verdict(rows: dict[tuple[str, str, str], MetricRow], environment: str, metric: str, label: str) -> str:
    """Where SOC stands in one column of our runs: bold best, highest without significance, or behind whom."""
    column = [
        row for (env, _, name), row in rows.items() if env == environment and name == metric and math.isfinite(row.mean)
    ]
    soc = next((row for row in column if row.algorithm == "SOC"), None)
    if soc is None:
        return f"{label}: SOC has no complete run yet."
    if soc.bold:
        return f"{label}: SOC best (bold: Welch p < {ALPHA} against every other row)."
    above = sorted((row for row in column if row.mean > soc.mean), key=lambda row: -row.mean)
    if not above:
        return f"{label}: SOC's mean is the highest, but not significantly above every other row (not bold)."
    bold = [row.algorithm for row in column if row.bold]
    ahead = ", ".join(f"{row.algorithm} ({row.mean:.2f})" for row in above)
    return f"{label}: SOC ({soc.mean:.2f}) is not best; higher means: {ahead}" + (
        f"; {bold[0]} significantly best." if bold else "; no row significantly best."
    )


def _heading(name: str, title: str, experiment: Loaded | None) -> list[str]:
    """An experiment's section heading, with 'not run yet' or 'partial' where that is so."""
    lines = [f"### {title}", ""]
    if experiment is None:
        return [*lines, f"`{name}` not run yet.", ""]
    if experiment.n_complete < experiment.n_planned:
        complete = f"{experiment.n_complete}/{experiment.n_planned}"
        lines += [f"Partial: {complete} trials complete (see the status above).", ""]
    return lines


def _cells(experiment: Loaded, environment: str, algorithm: str) -> tuple[MetricRow | None, str, str, str]:
    """(V's row, 'V (n)', normalised AUC, raw AUC) of one group, formatted as the report does."""
    v, auc, raw = (experiment.rows.get((environment, algorithm, metric)) for metric in METRICS)
    n = f" ({v.n})" if v is not None and v.n >= 2 else ""
    return v, f"{format_cell(v)}{n}", format_cell(auc), format_cell(raw, 0)


def minigrid_tables(loaded: dict[str, Loaded | None]) -> list[str]:
    """Per MiniGrid domain: every row's V and AUC, ours beside the thesis's, with the test of each V."""
    lines = []
    for name, environment in MINIGRID.items():
        experiment = loaded[name]
        lines += _heading(name, environment, experiment)
        if experiment is None:
            continue
        lines += [
            (
                "| row | V ours (n) | V thesis (n=10) | V ours vs thesis (Welch) | AUC ours, normalised "
                "| AUC ours, raw | AUC thesis |"
            ),
            "|---|---|---|---|---|---|---|",
        ]
        for algorithm in ROWS:
            v, v_cell, auc, raw = _cells(experiment, environment, algorithm)
            thesis = THESIS_TABLE_5_6.get((algorithm, environment))
            lines.append(
                f"| {algorithm} | {v_cell} | {_thesis_cell(thesis[0], 2) if thesis else '—'} "
                f"| {against_thesis(v, thesis[0]) if thesis else '—'} | {auc} | {raw} "
                f"| {_thesis_cell(thesis[1], 0) if thesis else '—'} |"
            )
        lines += [
            "",
            f"- {soc_verdict(experiment.rows, environment, METRIC_V, 'V')}",
            f"- {soc_verdict(experiment.rows, environment, METRIC_AUC, 'AUC')}",
            "",
        ]
    return lines


def bandits_and_reacher_tables(loaded: dict[str, Loaded | None]) -> list[str]:
    """SOC against OC in each Moving Bandits goal count and in Reacher: V and AUC."""
    lines = []
    for name, title in (
        ("reproduction_moving_bandits", "Moving Bandits (Figs 5-6, 5-7)"),
        ("reproduction_reacher", "Sparse Reacher (Fig. 5-8)"),
    ):
        experiment = loaded[name]
        lines += _heading(name, title, experiment)
        if experiment is None:
            continue
        lines += ["| environment | row | V (n) | AUC, normalised | AUC, raw |", "|---|---|---|---|---|"]
        environments = list(dict.fromkeys(environment for environment, _, _ in experiment.rows))
        for environment in environments:
            for algorithm in ("SOC", "OC"):
                _, v_cell, auc, raw = _cells(experiment, environment, algorithm)
                lines.append(f"| {environment} | {algorithm} | {v_cell} | {auc} | {raw} |")
        lines.append("")
    return lines


def welch_cell(a: list[float], b: list[float]) -> str:
    """Mean difference a - b and Welch's p, or '—' with fewer than two seeds on a side."""
    a, b = [x for x in a if math.isfinite(x)], [x for x in b if math.isfinite(x)]
    if len(a) < 2 or len(b) < 2:
        return "—"
    return f"{sum(a) / len(a) - sum(b) / len(b):+.2f} (p={welch_p_value(a, b):.2f})"


def lead(experiment: Loaded, environment: str, first: str, second: str, metric: str) -> str:
    """``first``'s lead over ``second`` in ``metric`` over their complete seeds, with Welch's p."""
    samples = experiment.samples
    return welch_cell(samples.get((environment, first, metric), []), samples.get((environment, second, metric), []))


def moving_bandits_authors_tables(loaded: dict[str, Loaded | None]) -> list[str]:
    """Figs 5-6 and 5-7 on the authors' task: every row's V and AUC per goal count, then SOC - OC and the causal row."""
    lines = [
        "| goals | budget (env steps) | row | V (n) | AUC, normalised | AUC, raw |",
        "|---|---|---|---|---|---|",
    ]
    gaps = [
        "| goals | SOC - OC, AUC (Welch p) | SOC - OC, V (Welch p) | SOC - no bottleneck, AUC (Welch p) |",
        "|---|---|---|---|",
    ]
    for goals, name in zip(GOAL_COUNTS, MOVING_BANDITS_AUTHORS, strict=True):
        experiment = loaded[name]
        if experiment is None:
            lines.append(f"| {goals} | | `{name}` not run yet | | | |")
            continue
        environment = f"authors-{goals}"
        for algorithm in ("SOC", "OC", NO_BOTTLENECK):
            if (environment, algorithm, METRIC_V) not in experiment.rows:
                continue
            _, v_cell, auc, raw = _cells(experiment, environment, algorithm)
            lines.append(f"| {goals} | {experiment.budget:,.0f} | {algorithm} | {v_cell} | {auc} | {raw} |")

        gaps.append(
            f"| {goals} | {lead(experiment, environment, 'SOC', 'OC', METRIC_AUC)} "
            f"| {lead(experiment, environment, 'SOC', 'OC', METRIC_V)} "
            f"| {lead(experiment, environment, 'SOC', NO_BOTTLENECK, METRIC_AUC)} |"
        )
    return [
        *lines,
        "",
        "Fig. 5-7: SOC's lead, mean over seeds (complete runs only; '—': under two seeds a side).",
        "",
        *gaps,
        "",
    ]


def sharing_table(loaded: dict[str, Loaded | None]) -> list[str]:
    """Fig. 5-9: each sharing row's V and AUC, its AUC against SOC's (Welch), our rank and the thesis's."""
    experiment = loaded[SHARING]
    lines = _heading(SHARING, "What options share (Fig. 5-9), DoorKey-6x6", experiment)
    if experiment is None:
        return lines
    environment = "DoorKey-6x6"
    present = [row for row in SHARING_ROWS if (environment, row, METRIC_AUC) in experiment.rows]
    mean_auc = {row: experiment.rows[(environment, row, METRIC_AUC)].mean for row in present}
    ranked = sorted(present, key=lambda row: mean_auc[row])  # lowest first
    names = ("lowest", "second lowest", "third lowest")
    lines += [
        "| row | V (n) | AUC, normalised | AUC, raw | AUC - SOC's (Welch p) | our rank by mean AUC | thesis's rank |",
        "|---|---|---|---|---|---|---|",
    ]
    for row in present:
        _, v_cell, auc, raw = _cells(experiment, environment, row)
        gap = "—" if row == "SOC" else lead(experiment, environment, row, "SOC", METRIC_AUC)
        position = ranked.index(row)
        ours = names[position] if position < len(names) else f"{len(present) - position} of {len(present)} from the top"
        thesis = THESIS_FIG_5_9_FROM_THE_BOTTOM.get(row, "above those")
        lines.append(f"| {row} | {v_cell} | {auc} | {raw} | {gap} | {ours} | {thesis} |")
    return [*lines, ""]


def auc_versus_goals_figure(loaded: dict[str, Loaded | None], path: Path) -> bool:
    """Fig. 5-7's figure: normalised AUC (mean ± std over seeds) against the number of goals; False if no data."""
    series = {}
    for goals, name in zip(GOAL_COUNTS, MOVING_BANDITS_AUTHORS, strict=True):
        experiment = loaded[name]
        for algorithm in ("SOC", "OC", NO_BOTTLENECK):
            row = experiment.rows.get((f"authors-{goals}", algorithm, METRIC_AUC)) if experiment else None
            if row is not None and math.isfinite(row.mean):
                series.setdefault(algorithm, []).append((goals, row.mean, row.std if math.isfinite(row.std) else 0.0))
    if not series:
        return False
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(figsize=(5, 3.5))
    for offset, (algorithm, points) in zip((-0.03, 0.0, 0.03), series.items(), strict=False):
        goals, means, stds = zip(*points, strict=True)
        axes.errorbar([g * (1 + offset) for g in goals], means, yerr=stds, marker="o", capsize=3, label=algorithm)
    axes.set(xscale="log", xticks=GOAL_COUNTS, xlabel="goals (1 true, the rest distractors)", ylabel="normalised AUC")
    axes.set_xticklabels([str(goals) for goals in GOAL_COUNTS])
    axes.set_ylim(0, 1)
    axes.set_title("Moving Bandits, the authors' task: AUC vs goals", fontsize=10)
    axes.legend(fontsize=8)
    figure.tight_layout()
    figure.savefig(path, dpi=120)
    plt.close(figure)
    return True


def protocol_table(loaded: dict[str, Loaded | None]) -> list[str]:
    """Per experiment: budget, seeds, evaluation, trials complete, trial hours."""
    lines = [
        "| experiment | budget (env steps) | seeds | evaluation | trials complete | trial hours (two at a time) |",
        "|---|---|---|---|---|---|",
    ]
    for name in EXPERIMENTS:
        experiment = loaded[name]
        if experiment is None:
            lines.append(f"| `{name}` | | | not run yet | | |")
            continue
        lines.append(
            f"| `{name}` | {experiment.budget:,.0f} | {', '.join(map(str, experiment.seeds))} "
            f"| {experiment.evaluation} | {experiment.n_complete}/{experiment.n_planned} "
            f"| {experiment.trial_seconds / 3600:.1f} |"
        )
    unfinished = [line for name in EXPERIMENTS if loaded[name] for line in loaded[name].status_lines]
    if unfinished:
        lines += ["", "Not complete yet:", "", *(f"- {line}" for line in unfinished)]
    return lines


def figure_list(loaded: dict[str, Loaded | None]) -> list[str]:
    """A link to every collected report figure: the learning curves, Moving Bandits' AUC against goals."""
    figures = [figure for name in EXPERIMENTS if loaded[name] for figure in loaded[name].figures]
    if any(loaded[name] for name in MOVING_BANDITS_AUTHORS):
        figures.append(AUC_VERSUS_GOALS_FIGURE)  # drawn by `tables` from the same files
    return [f"- [`{figure}`]({figure})" for figure in figures] or ["None collected yet."]


def results_tables(loaded: dict[str, Loaded | None]) -> str:
    return "\n".join(
        [
            "## Protocol and status",
            "",
            *protocol_table(loaded),
            "",
            "## MiniGrid (thesis Table 5.6)",
            "",
            *minigrid_tables(loaded),
            "## SOC against OC",
            "",
            *bandits_and_reacher_tables(loaded),
            "### Moving Bandits as the authors ran it (Figs 5-6, 5-7; moving_bandits_study.md)",
            "",
            *moving_bandits_authors_tables(loaded),
            "## Sharing between options",
            "",
            *sharing_table(loaded),
            "## Figures",
            "",
            *figure_list(loaded),
        ]
    ).rstrip()


def headline_table(loaded: dict[str, Loaded | None]) -> str:
    """The top README's table: final V per MiniGrid domain, ours (3 seeds) beside the thesis's (10)."""
    header = "| V (final evaluation return) | " + " | ".join(
        f"{environment} ours | thesis" for environment in MINIGRID.values()
    )
    lines = [header + " |", "|---|" + "---|---|" * len(MINIGRID)]
    for algorithm in ROWS:
        cells = []
        for name, environment in MINIGRID.items():
            experiment = loaded[name]
            row = experiment.rows.get((environment, algorithm, METRIC_V)) if experiment else None
            thesis = THESIS_TABLE_5_6.get((algorithm, environment))
            cells += [format_cell(row), _thesis_cell(thesis[0], 2) if thesis else "—"]
        lines.append(f"| {algorithm} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def replaced(text: str, begin: str, end: str, body: str, path: Path) -> str:
    pattern = re.compile(re.escape(begin) + r".*?" + re.escape(end), re.DOTALL)
    if not pattern.search(text):
        raise SystemExit(f"{path}: no '{begin}' ... '{end}' markers")
    return pattern.sub(lambda _: f"{begin}\n{body}\n{end}", text, count=1)


def generated_files(results: Path = RESULTS) -> dict[Path, str]:
    """The two files as ``tables`` would write them."""
    loaded = {name: load(name, results) for name in EXPERIMENTS}
    bodies = {RESULTS_README: results_tables(loaded), TOP_README: headline_table(loaded)}
    return {path: replaced(path.read_text(), *MARKERS[path], bodies[path], path) for path in MARKERS}


def collect(directory: Path, results: Path | None = None) -> Path:
    """Rebuilds the experiment's report where it ran and copies its small files to ``results`` (``RESULTS``).

    An earlier copy's trials are replaced when the run holds every trial that copy had complete (it carried
    them over, or ran them again), so that partial trials of a lost run do not stay beside their reruns.
    """
    if directory.name not in EXPERIMENTS:
        raise SystemExit(f"{directory}: not one of the reproduction's experiments {EXPERIMENTS}")
    build_report(directory)
    destination = (results or RESULTS) / directory.name
    if (destination / SPEC_FILE).is_file() and complete_trials(destination) <= complete_trials(directory):
        shutil.rmtree(destination / "trials", ignore_errors=True)
    return export_small_files(directory, destination)


def complete_trials(directory: Path) -> set[str]:
    return {run.trial_key for run in load_experiment(directory).complete_runs()}


def run(storage: Path, names: list[str]) -> bool:
    """Runs (or resumes) each experiment in turn and collects it; True when every one completed.

    A new run keeps the complete trials already committed under ``RESULTS/<name>`` (``carry_from``), so
    that trials finished in an earlier session, whose Tune storage is gone, are not run again.

    The chain stops at the first experiment left incomplete (a Ctrl-C, which Tune turns into an orderly
    stop, or trials that failed past their retries), so that a rerun resumes it before starting the next.
    """
    for name in names:
        path = REPO / "tune_configs" / "reproduction" / f"{name}.yaml"
        resume = (storage / name / TUNER_STATE_FILE).exists()
        committed = RESULTS / name
        carry_from = committed if not resume and (committed / SPEC_FILE).is_file() else None
        groups = run_experiment(path, storage=storage, resume=resume, carry_from=carry_from).report.groups
        print(collect(storage / name), flush=True)
        complete, planned = sum(len(g.complete) for g in groups), sum(g.n_planned for g in groups)
        if complete < planned:
            print(f"{name}: {complete}/{planned} trials complete; stopped here, rerun to resume", flush=True)
            return False
    return True


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    commands = parser.add_subparsers(dest="command", required=True)
    run_parser = commands.add_parser("run", help="run or resume the experiments in turn, collecting each")
    run_parser.add_argument("--storage", type=Path, default=REPO / "results")
    run_parser.add_argument("--only", default=",".join(EXPERIMENTS), help="comma-separated experiment names")
    collect_parser = commands.add_parser("collect", help="rebuild experiments' reports and keep their small files")
    collect_parser.add_argument("experiments", nargs="+", type=Path, help="experiment directories (STORAGE/NAME)")
    tables_parser = commands.add_parser("tables", help="write the generated tables from the committed files")
    tables_parser.add_argument("--check", action="store_true", help="write nothing; exit 1 if a file would change")
    args = parser.parse_args(argv)
    if args.command == "run":
        unknown = set(args.only.split(",")) - set(EXPERIMENTS)
        if unknown:
            raise SystemExit(f"--only: {sorted(unknown)} not among {EXPERIMENTS}")
        return 0 if run(args.storage.resolve(), args.only.split(",")) else 1
    if args.command == "collect":
        for directory in args.experiments:
            print(collect(directory))
        return 0
    if not args.check:
        auc_versus_goals_figure(
            {name: load(name) for name in MOVING_BANDITS_AUTHORS}, RESULTS / AUC_VERSUS_GOALS_FIGURE
        )
    stale = []
    for path, text in generated_files().items():
        if path.read_text() != text:
            stale.append(path)
            if not args.check:
                path.write_text(text)
    if args.check and stale:
        print(f"out of date: {', '.join(map(str, stale))}; run python benchmarks/reproduction.py tables")
        return 1
    print("unchanged" if not stale else f"wrote {', '.join(map(str, stale))}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
