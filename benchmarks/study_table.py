"""The table of a learning study: per row, env steps to a target return, V, AUC, option duration, speed, time.

Reads experiment directories written by ``soc-rllib tune`` (their report must
exist: ``soc-rllib report DIR`` rebuilds it), keeps the small files of each
(report, curves, every trial's ``params.json`` and ``result.json``; no
checkpoints) under ``--copy-to``, and writes one Markdown table per experiment:

    python benchmarks/study_table.py results/study_doorkey_screen --target 0.8 \\
        --copy-to benchmarks/results/doorkey_study --out benchmarks/results/doorkey_study.md

Every number is taken over the complete runs of a row (mean ± sample std, n);
"env steps to target" is the first evaluation at or above ``--target``,
given as the mean over the runs that reached it and the count that did.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from soc_rllib.algorithms.soc.columns import POLICY_ENTROPY
from soc_rllib.experiments import result_keys as keys
from soc_rllib.experiments.metrics import first_at_or_above
from soc_rllib.experiments.report import (
    METRIC_AUC,
    METRIC_V,
    build_report,
    export_small_files,
    format_mean_std,
    load_experiment,
    run_metric,
    summarise,
)


def first_reaching(run, target: float) -> float:
    """Env steps of the first evaluation at or above ``target``; NaN if none."""
    index = first_at_or_above(run.eval_return, target)
    return float("nan") if index is None else float(run.env_steps[index])


def study_table(experiment_dir: Path, target: float) -> str:
    experiment = load_experiment(experiment_dir)
    _, _, groups = summarise(experiment)
    lines = [
        f"### {experiment.name}",
        "",
        f"Budget {experiment.budget_env_steps:,.0f} env steps per run; mean ± std over the complete runs (n).",
        "",
        (
            f"| environment | row | n | env steps to eval >= {target} (reached) | final V | normalised AUC "
            "| mean option duration | termination rate | policy entropy | env steps/s | wall-clock (min) |"
        ),
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for group in groups:
        runs = group.complete
        reached = [first_reaching(run, target) for run in runs]
        hit = [steps for steps in reached if math.isfinite(steps)]
        to_target = f"{np.mean(hit):,.0f} ({len(hit)}/{len(runs)})" if hit else f"not reached (0/{len(runs)})"
        budget = group.budget_env_steps
        lines.append(
            "| "
            + " | ".join(
                [
                    group.environment,
                    group.algorithm,
                    f"{len(runs)}/{group.n_planned}",
                    to_target,
                    format_mean_std([run_metric(run, METRIC_V, budget) for run in runs]),
                    format_mean_std([run_metric(run, METRIC_AUC, budget) for run in runs]),
                    format_mean_std([run.last(keys.MEAN_OPTION_DURATION) for run in runs], ".1f"),
                    format_mean_std([run.last(keys.TERMINATION_RATE) for run in runs], ".3f"),
                    format_mean_std([run.last(keys.LEARNER_PREFIX + POLICY_ENTROPY) for run in runs]),
                    format_mean_std([run.env_steps_per_s for run in runs], ".0f"),
                    format_mean_std([run.last(keys.WALL_CLOCK_S) / 60 for run in runs], ".1f"),
                ]
            )
            + " |"
        )
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("experiments", nargs="+", type=Path, help="experiment directories (STORAGE/NAME)")
    parser.add_argument("--target", type=float, default=0.8)
    parser.add_argument("--copy-to", type=Path, help="keep each experiment's small files under this directory")
    parser.add_argument("--out", type=Path, help="write the tables to this Markdown file (default: print)")
    args = parser.parse_args()
    tables = []
    for experiment_dir in args.experiments:
        build_report(experiment_dir)
        tables.append(study_table(experiment_dir, args.target))
        if args.copy_to:
            export_small_files(experiment_dir, args.copy_to / experiment_dir.name)
    text = "\n\n".join(tables) + "\n"
    if args.out:
        args.out.write_text(text)
    print(text)


if __name__ == "__main__":
    main()
