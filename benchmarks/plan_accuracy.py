"""How far is the plan's time estimate from the trials that ran? Per committed experiment and row.

For every experiment file of ``tune_configs/`` whose run is committed under ``benchmarks/results/`` (a folder
of the experiment's name holding ``trials.csv``), sets beside each other, per row: the training rate the plan
assumes for one of its trials (its measured row of ``benchmarks/results/throughput.md``, scaled to the trial's
replay ratio and to the CPUs one trial holds) and the trials' own training env steps/s (``trials.csv``, the mean
of each trial's per-interval throughput, evaluation excluded), then the plan's seconds per trial (training
only) against the trials' wall-clock (evaluation and checkpoints included). The committed runs ran beside other
work on a shared machine, so a ratio says how far the estimate can be off there, not what an idle machine does.

    python benchmarks/plan_accuracy.py [--out benchmarks/results/plan_accuracy.md]
"""

from __future__ import annotations

import argparse
import csv
import statistics
from collections import defaultdict
from pathlib import Path

from soc_rllib.experiments import load_spec
from soc_rllib.experiments.planning import MEASURED_CPUS, THROUGHPUT_ROW, trial_cpus, trial_env_steps_per_s

REPO = Path(__file__).resolve().parents[1]
RESULTS = REPO / "benchmarks" / "results"


def committed_runs() -> dict[str, Path]:
    """Experiment name -> the committed folder that holds its ``trials.csv``."""
    return {path.parent.name: path.parent for path in sorted(RESULTS.rglob("trials.csv"))}


def rows_of(spec_path: Path, run_dir: Path) -> list[dict]:
    spec = load_spec(spec_path)
    assumed, cpus = {}, {}
    for trial in spec.trials:
        if trial.algorithm not in assumed and THROUGHPUT_ROW[trial.algorithm_name] is not None:
            cpus[trial.algorithm] = trial_cpus(spec, trial)
            assumed[trial.algorithm] = trial_env_steps_per_s(spec, trial) * cpus[trial.algorithm] / MEASURED_CPUS
    measured = defaultdict(lambda: {"rate": [], "seconds": []})
    with (run_dir / "trials.csv").open(encoding="utf-8") as handle:
        for record in csv.DictReader(handle):
            if record["status"] != "complete" or not record["env_steps_per_s"] or not record["wall_clock_s"]:
                continue
            measured[record["algorithm"]]["rate"].append(float(record["env_steps_per_s"]))
            measured[record["algorithm"]]["seconds"].append(float(record["wall_clock_s"]))
    rows = []
    for algorithm, rate in assumed.items():
        found = measured.get(algorithm)
        if not found or not found["rate"]:
            continue
        planned_s = spec.budget_env_steps / rate
        rows.append(
            {
                "experiment": spec.name,
                "row": algorithm,
                "trials": len(found["rate"]),
                "assumed": rate,
                "measured": statistics.median(found["rate"]),
                "planned_s": planned_s,
                "wall_s": statistics.median(found["seconds"]),
            }
        )
    return rows


def table(rows: list[dict]) -> str:
    lines = [
        (
            "| experiment | row | trials | plan's env steps/s per trial | trained env steps/s (median) | measured / plan "
            "| plan's minutes per trial | wall-clock minutes (median) | wall-clock / plan |"
        ),
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['experiment']} | {r['row']} | {r['trials']} | {r['assumed']:.0f} | {r['measured']:.0f} "
            f"| {r['measured'] / r['assumed']:.2f} | {r['planned_s'] / 60:.1f} | {r['wall_s'] / 60:.1f} "
            f"| {r['wall_s'] / r['planned_s']:.2f} |"
        )
    ratios = [r["wall_s"] / r["planned_s"] for r in rows]
    if ratios:
        lines += [
            "",
            (
                f"Wall-clock / plan over the {len(ratios)} rows: median {statistics.median(ratios):.2f}, "
                f"range {min(ratios):.2f}-{max(ratios):.2f}."
            ),
        ]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, help="also write the table here")
    args = parser.parse_args(argv)
    runs = committed_runs()
    rows = []
    for spec_path in sorted((REPO / "tune_configs").rglob("*.yaml")):
        name = load_spec(spec_path).name
        if name in runs:
            rows += rows_of(spec_path, runs[name])
    text = (
        "# The plan's time estimate against the committed runs\n\n"
        "`python benchmarks/plan_accuracy.py`: per committed experiment and row, the rate the plan assumes for one "
        "trial and the trials' own training rate, the plan's training minutes per trial and the trials' wall-clock "
        "(evaluation and checkpoints included). The runs shared their machine with other work.\n\n" + table(rows)
    )
    print(text)
    if args.out:
        args.out.write_text(text, encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
