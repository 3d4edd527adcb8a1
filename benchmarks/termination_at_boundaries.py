"""Does beta fire where a DoorKey sub-task ends? Termination at sub-task boundaries against elsewhere.

Reads the option analyses that ``benchmarks/option_subtasks.py`` keeps (``option_analysis.json`` of
``soc-rllib analyze``: per step, beta of the running option at s_t, whether it fired, the sub-task of
s_t). A *boundary* step is the first state of a new sub-task (the key just picked up, the door just
opened); every other step but an episode's first is *elsewhere*. Options cut at sub-task boundaries
would show a beta there well above beta elsewhere; a ratio near 1 means beta fires at one rate
whatever the sub-task. Beside it, the mean correlation between two options' action probabilities on the
visited states (the analysis's ``option_correlation``): options that act alike have termination
advantages near 0, which leaves beta where its regulariser puts it. One row per run, then per study row
the mean over its runs.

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

from soc_rllib.experiments.report import format_mean_std

SEED_IN_NAME = re.compile(r"^(?P<row>.+?)_(?P<env>[^_]+)_seed(?P<seed>\d+)_")
"""A trial directory's name: ROW_ENV_seedN_TRIALID (``runner._trial_dirname``)."""


def boundary_statistics(episodes: list[dict]) -> dict[str, float]:
    """Mean beta and fired share at boundary steps and elsewhere over ``episodes`` (analysis episode details)."""
    at_boundary, elsewhere = [], []
    for episode in episodes:
        steps = episode["steps"]
        subtask, beta, fired = steps["subtask"], steps["beta"], steps["beta_fired"]
        for t in range(1, len(beta)):  # step 0 starts the episode: beta is 1 by definition
            (at_boundary if subtask[t] != subtask[t - 1] else elsewhere).append((beta[t], fired[t]))
    boundary, other = np.asarray(at_boundary, dtype=float), np.asarray(elsewhere, dtype=float)
    if not boundary.size or not other.size:
        return {"boundary_steps": len(boundary), "other_steps": len(other)} | dict.fromkeys(
            ("beta_at_boundary", "beta_elsewhere", "fired_at_boundary", "fired_elsewhere", "ratio"), float("nan")
        )
    beta_boundary, beta_other = float(boundary[:, 0].mean()), float(other[:, 0].mean())
    return {
        "boundary_steps": len(boundary),
        "other_steps": len(other),
        "beta_at_boundary": beta_boundary,
        "beta_elsewhere": beta_other,
        "fired_at_boundary": float(boundary[:, 1].mean()),
        "fired_elsewhere": float(other[:, 1].mean()),
        "ratio": beta_boundary / beta_other if beta_other > 0 else float("nan"),
    }


def mean_off_diagonal(matrix: list[list[float]]) -> float:
    """The mean correlation between two different options' action probabilities (1: the same policy)."""
    values = np.asarray(matrix, dtype=float)
    return float(values[~np.eye(len(values), dtype=bool)].mean()) if len(values) > 1 else float("nan")


def collect(analysis_dirs: list[Path]) -> list[dict]:
    """One record per ``option_analysis.json`` under the directories: its study, row, seed and statistics."""
    records = []
    for directory in analysis_dirs:
        for path in sorted(directory.rglob("option_analysis.json")):
            name = SEED_IN_NAME.match(path.parent.name)
            if name is None:
                continue
            analysis = json.loads(path.read_text(encoding="utf-8"))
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


def table(records: list[dict]) -> str:
    lines = [
        "| study | row | env | seed | boundary steps | beta at boundary | beta elsewhere | ratio | fired at boundary | fired elsewhere | option correlation |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in records:
        lines.append(
            f"| {r['study']} | {r['row']} | {r['env']} | {r['seed']} | {r['boundary_steps']} | {r['beta_at_boundary']:.3f} "
            f"| {r['beta_elsewhere']:.3f} | {r['ratio']:.2f} | {r['fired_at_boundary']:.2f} | {r['fired_elsewhere']:.2f} "
            f"| {r['option_correlation']:.2f} |"
        )
    groups = defaultdict(list)
    for r in records:
        groups[(r["study"], r["row"], r["env"])].append(r)
    lines += [
        "",
        "| study | row | env | runs | beta at boundary | beta elsewhere | ratio | option correlation |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for (study, row, env), runs in groups.items():
        column = {
            key: [run[key] for run in runs]
            for key in ("beta_at_boundary", "beta_elsewhere", "ratio", "option_correlation")
        }
        lines.append(
            f"| {study} | {row} | {env} | {len(runs)} | {format_mean_std(column['beta_at_boundary'])} "
            f"| {format_mean_std(column['beta_elsewhere'])} | {format_mean_std(column['ratio'])} "
            f"| {format_mean_std(column['option_correlation'])} |"
        )
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("analyses", nargs="+", type=Path, help="directories holding option_analysis.json files")
    parser.add_argument("--out", type=Path, help="write the tables (markdown) here as well")
    parser.add_argument("--json", type=Path, help="write every run's numbers here")
    args = parser.parse_args(argv)
    records = collect(args.analyses)
    if not records:
        parser.error("no option_analysis.json under the directories given")
    text = table(records)
    print(text)
    if args.out:
        args.out.write_text(text, encoding="utf-8")
    if args.json:
        args.json.write_text(json.dumps(records, indent=1) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
