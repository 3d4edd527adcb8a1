"""Does beta fire where a DoorKey sub-task ends? Termination at sub-task boundaries against elsewhere.

Reads the option analyses that ``benchmarks/option_subtasks.py`` keeps (``option_analysis.json.gz``, or
the ``option_analysis.json`` of ``soc-rllib analyze``: per step, beta of the running option at s_t, whether it fired, the sub-task of
s_t). A *boundary* step is the first state of a new sub-task (the key just picked up, the door just
opened); every other step but an episode's first is *elsewhere*. Options cut at sub-task boundaries
would show a beta there well above beta elsewhere; a ratio near 1 means beta fires at one rate
whatever the sub-task. Beside it, the mean correlation between two options' action probabilities on the
visited states (the analysis's ``option_correlation``): options that act alike have termination
advantages near 0, which leaves beta where its regulariser puts it. One row per run, then per study row
the mean over its runs. Analyses written since the advantage was recorded also give the termination
advantage A(s_t, omega_{t-1}) = Q(s_t, omega_{t-1}) - V(s_t) that beta's loss reads, at boundaries and
elsewhere, and its spread elsewhere: beta leaves its prior's rate only where A is large.

    python benchmarks/termination_at_boundaries.py benchmarks/results/options_study/analyses/* \\
        --out benchmarks/results/options_study/termination_at_boundaries.md \\
        --json benchmarks/results/options_study/termination_at_boundaries.json
"""

from __future__ import annotations

import argparse
import json
import re
from collections import defaultdict
from pathlib import Path

import numpy as np

from soc_rllib.analysis.option_analysis import JSON_FILE, KEPT_JSON_FILE, read_analysis
from soc_rllib.experiments.report import format_mean_std

SEED_IN_NAME = re.compile(r"^(?P<row>.+?)_(?P<env>[^_]+)_seed(?P<seed>\d+)_")
"""A trial directory's name: ROW_ENV_seedN_TRIALID (``runner._trial_dirname``)."""


STEP_VALUES = ("beta", "fired", "advantage")
"""Per step: beta of the running option, whether it fired, its termination advantage (newer analyses only)."""


def boundary_statistics(episodes: list[dict]) -> dict[str, float]:
    """Means of beta, fired and the termination advantage at boundary steps and elsewhere over ``episodes``."""
    at_boundary, elsewhere = [], []
    for episode in episodes:
        steps = episode["steps"]
        subtask = steps["subtask"]
        advantage = steps.get("termination_advantage") or [None] * len(subtask)
        for t in range(1, len(subtask)):  # step 0 starts the episode: beta is 1 by definition
            values = (steps["beta"][t], steps["beta_fired"][t], np.nan if advantage[t] is None else advantage[t])
            (at_boundary if subtask[t] != subtask[t - 1] else elsewhere).append(values)
    boundary = np.asarray(at_boundary, dtype=float).reshape(-1, len(STEP_VALUES))
    other = np.asarray(elsewhere, dtype=float).reshape(-1, len(STEP_VALUES))
    stats = {"boundary_steps": len(boundary), "other_steps": len(other)}
    for column, name in enumerate(STEP_VALUES):
        for where, values in (("at_boundary", boundary), ("elsewhere", other)):
            finite = values[:, column][np.isfinite(values[:, column])]
            stats[f"{name}_{where}"] = float(finite.mean()) if finite.size else float("nan")
    finite_other = other[:, 2][np.isfinite(other[:, 2])]
    stats["advantage_spread"] = float(finite_other.std()) if finite_other.size > 1 else float("nan")
    stats["ratio"] = (
        stats["beta_at_boundary"] / stats["beta_elsewhere"] if stats["beta_elsewhere"] > 0 else float("nan")
    )
    return stats


def mean_off_diagonal(matrix: list[list[float]]) -> float:
    """The mean correlation between two different options' action probabilities (1: the same policy)."""
    values = np.asarray(matrix, dtype=float)
    return float(values[~np.eye(len(values), dtype=bool)].mean()) if len(values) > 1 else float("nan")


def collect(analysis_dirs: list[Path]) -> list[dict]:
    """One record per analysis under the directories (kept or not): its study, row, seed and statistics."""
    records = []
    for directory in analysis_dirs:
        paths = (path for path in directory.rglob("option_analysis.json*") if path.name in (JSON_FILE, KEPT_JSON_FILE))
        for path in sorted(paths):
            name = SEED_IN_NAME.match(path.parent.name)
            if name is None:
                continue
            analysis = read_analysis(path)
            stats = analysis["statistics"]
            records.append(
                {
                    "study": path.parent.parent.name,
                    "row": name["row"].replace("_", " "),
                    "env": name["env"],
                    "seed": int(name["seed"]),
                    "mean_duration_steps": stats["duration"]["mean"],
                    "option_correlation": mean_off_diagonal(analysis["option_correlation"]["matrix"]),
                    **boundary_statistics(analysis["episode_details"]),
                }
            )
    return records


def header(columns: tuple[str, ...]) -> list[str]:
    return ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]


def table(records: list[dict]) -> str:
    run_columns = ("study", "row", "env", "seed", "boundary steps", "beta at boundary", "beta elsewhere", "ratio")
    run_columns += ("fired at boundary", "fired elsewhere", "option correlation", "A at boundary", "A elsewhere")
    lines = header(run_columns + ("A's spread elsewhere",))
    for r in records:
        lines.append(
            f"| {r['study']} | {r['row']} | {r['env']} | {r['seed']} | {r['boundary_steps']} | {r['beta_at_boundary']:.3f} "
            f"| {r['beta_elsewhere']:.3f} | {r['ratio']:.2f} | {r['fired_at_boundary']:.2f} | {r['fired_elsewhere']:.2f} "
            f"| {r['option_correlation']:.2f} | {r['advantage_at_boundary']:.4f} | {r['advantage_elsewhere']:.4f} "
            f"| {r['advantage_spread']:.4f} |"
        )
    groups = defaultdict(list)
    for r in records:
        groups[(r["study"], r["row"], r["env"])].append(r)
    row_columns = ("study", "row", "env", "runs", "beta at boundary", "beta elsewhere", "ratio", "option correlation")
    lines += ["", *header(row_columns + ("A at boundary", "A elsewhere"))]
    for (study, row, env), runs in groups.items():
        column = {
            key: [run[key] for run in runs]
            for key in (
                "beta_at_boundary",
                "beta_elsewhere",
                "ratio",
                "option_correlation",
                "advantage_at_boundary",
                "advantage_elsewhere",
            )
        }
        lines.append(
            f"| {study} | {row} | {env} | {len(runs)} | {format_mean_std(column['beta_at_boundary'])} "
            f"| {format_mean_std(column['beta_elsewhere'])} | {format_mean_std(column['ratio'])} "
            f"| {format_mean_std(column['option_correlation'])} "
            f"| {format_mean_std(column['advantage_at_boundary'], '.4f')} "
            f"| {format_mean_std(column['advantage_elsewhere'], '.4f')} |"
        )
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "analyses", nargs="+", type=Path, help="directories holding option analyses (.json or .json.gz)"
    )
    parser.add_argument("--out", type=Path, help="write the tables (markdown) here as well")
    parser.add_argument("--json", type=Path, help="write every run's numbers here")
    args = parser.parse_args(argv)
    records = collect(args.analyses)
    if not records:
        parser.error("no option_analysis.json(.gz) under the directories given")
    text = table(records)
    print(text)
    if args.out:
        args.out.write_text(text, encoding="utf-8")
    if args.json:
        args.json.write_text(json.dumps(records, indent=1) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
