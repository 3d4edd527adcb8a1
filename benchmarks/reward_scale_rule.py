"""The reward-scale screens' rule (``benchmarks/results/cartpole.md``), applied to their experiment directories.

V is each complete run's final evaluation return divided by its env's ``scale`` (``env_config``), so in
CartPole-v1's units; each row gives its mean and sample std over its complete seeds at each scale. A row
**learns CartPole** if its mean V at x1 is at least ``--learns`` (400); it is **scale-free** if at every other
scale its mean V is within its x1 std of its x1 mean, or above it. A verdict needs every planned seed of the
row complete at every scale; otherwise the row reads "incomplete". Several directories (the first screen
and a later one) make one table, so that later rows read beside the first screen's baseline.

    python benchmarks/reward_scale_rule.py DIR [DIR ...] [--out FILE]
"""

from __future__ import annotations

import argparse
import json
import math
from collections import defaultdict
from pathlib import Path

import numpy as np

from soc_rllib.experiments.report import COMPLETE, load_experiment
from soc_rllib.experiments.report.summary import METRIC_V, run_metric

LEARNS_CARTPOLE = 400.0


def scale_by_trial(experiment_dir: Path) -> dict[str, float]:
    """Each planned trial's reward scale, read off the experiment's plan (``env_config.scale``, 1 without)."""
    plan = json.loads((experiment_dir / "experiment_spec.json").read_text())
    return {trial["trial_key"]: float(trial["env_config"].get("scale", 1.0)) for trial in plan["trials"]}


def values_by_row(experiment_dirs: list[Path]) -> tuple[dict, dict]:
    """(row -> scale -> V of each complete run, row -> scale -> planned runs)."""
    values: dict[str, dict[float, list[float]]] = defaultdict(lambda: defaultdict(list))
    planned: dict[str, dict[float, int]] = defaultdict(lambda: defaultdict(int))
    for directory in experiment_dirs:
        experiment = load_experiment(directory)
        scales = scale_by_trial(directory)
        for trial in experiment.planned:
            planned[trial["algorithm"]][scales[trial["trial_key"]]] += 1
        for run in experiment.runs:
            if run.status(experiment.budget_env_steps) != COMPLETE:
                continue
            scale = scales[run.trial_key]
            values[run.algorithm][scale].append(run_metric(run, METRIC_V, experiment.budget_env_steps) / scale)
    return values, planned


def mean_std(samples: list[float]) -> tuple[float, float]:
    if not samples:
        return math.nan, math.nan
    return float(np.mean(samples)), float(np.std(samples, ddof=1)) if len(samples) > 1 else math.nan


def verdict(by_scale: dict[float, list[float]], planned: dict[float, int], learns: float) -> str:
    """The rule's reading of one row: learns CartPole, scale-free, or incomplete."""
    if any(len(by_scale.get(scale, [])) < count for scale, count in planned.items()) or 1.0 not in planned:
        return "incomplete"
    mean_x1, std_x1 = mean_std(by_scale[1.0])
    scale_free = all(mean_std(by_scale[scale])[0] >= mean_x1 - std_x1 for scale in planned if scale != 1.0)
    return (
        f"{'learns' if mean_x1 >= learns else 'does not learn'} CartPole; "
        f"{'scale-free' if scale_free else 'not scale-free'}"
    )


def rule_table(experiment_dirs: list[Path], learns: float = LEARNS_CARTPOLE) -> str:
    values, planned = values_by_row(experiment_dirs)
    scales = sorted({scale for row in planned.values() for scale in row}, key=lambda s: (s != 1.0, -s))
    lines = [
        "| row | " + " | ".join(f"x{scale:g}" for scale in scales) + " | verdict |",
        "|---|" + "---|" * len(scales) + "---|",
    ]
    for row in planned:
        cells = []
        for scale in scales:
            samples = values[row].get(scale, [])
            mean, std = mean_std(samples)
            count = f" ({len(samples)} of {planned[row][scale]})" if len(samples) < planned[row].get(scale, 0) else ""
            shown = f"{mean:.1f} ± {std:.1f}" if len(samples) > 1 else f"{mean:.1f}"
            cells.append(f"{shown}{count}" if samples else "—")
        lines.append(f"| {row} | " + " | ".join(cells) + f" | {verdict(values[row], planned[row], learns)} |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("experiments", type=Path, nargs="+")
    parser.add_argument("--learns", type=float, default=LEARNS_CARTPOLE)
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args()
    table = rule_table(args.experiments, args.learns)
    print(table)
    if args.out:
        args.out.write_text(table + "\n")


if __name__ == "__main__":
    main()
