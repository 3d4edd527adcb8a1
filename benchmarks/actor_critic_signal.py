"""Does an actor-critic's policy leave the uniform one? Entropy and gradient norm over training, per domain.

Reads the reproduction's committed trials (``benchmarks/results/reproduction/reproduction_*``) and tables, for
A2C and A2C-RIM on each MiniGrid domain, the policy's entropy (``learner/entropy``; ln 7 = 1.946 is the uniform
policy over MiniGrid's seven actions) and the global gradient norm before clipping
(``learner/gradients_default_optimizer_global_norm``) at the first report, at half the budget and at the last,
each as mean ± std over the seeds, beside the final V and normalised AUC. A row whose entropy stays at ln 7 and
whose gradient norm stays near zero never got a reward signal to follow; one whose entropy falls learned.

    python benchmarks/actor_critic_signal.py --out benchmarks/results/reproduction/actor_critic_signal.md
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from soc_rllib.experiments.report import METRIC_AUC, METRIC_V, format_mean_std, load_experiment, run_metric, summarise
from soc_rllib.experiments.report.loading import TrialRun, as_number

REPRODUCTION = Path(__file__).resolve().parent / "results" / "reproduction"
DOMAINS = ("reproduction_empty", "reproduction_multiroom", "reproduction_doorkey")
ROWS = ("A2C", "A2C-RIM")
ENTROPY = "learner/entropy"
GRADIENT_NORM = "learner/gradients_default_optimizer_global_norm"
UNIFORM_ENTROPY = math.log(7)


def value_at(run: TrialRun, key: str, fraction: float) -> float:
    """``key`` at the first report at or past ``fraction`` of the run's reports (0: the first, 1: the last)."""
    values = [as_number(record.get(key)) for record in run.records]
    finite = [value for value in values if value is not None and math.isfinite(value)]
    if not finite:
        return float("nan")
    return float(finite[min(len(finite) - 1, math.ceil(fraction * (len(finite) - 1)))])


def table(reproduction: Path = REPRODUCTION) -> str:
    columns = (
        "domain",
        "row",
        "seeds",
        "final V",
        "AUC",
        "entropy: first / half / last",
        "gradient norm: first / half / last",
    )
    lines = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    for name in DOMAINS:
        experiment = load_experiment(reproduction / name)
        _, _, groups = summarise(experiment)
        for group in groups:
            if group.algorithm not in ROWS:
                continue
            runs = group.complete
            cells = []
            for key, spec in ((ENTROPY, ".3f"), (GRADIENT_NORM, ".4f")):
                cells.append(
                    " / ".join(format_mean_std([value_at(run, key, f) for run in runs], spec) for f in (0.0, 0.5, 1.0))
                )
            v = [run_metric(run, METRIC_V, group.budget_env_steps) for run in runs]
            auc = [run_metric(run, METRIC_AUC, group.budget_env_steps) for run in runs]
            lines.append(
                f"| {group.environment} | {group.algorithm} | {len(runs)} | {format_mean_std(v)} "
                f"| {format_mean_std(auc)} | {cells[0]} | {cells[1]} |"
            )
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--reproduction", type=Path, default=REPRODUCTION, help="the reproduction's committed files")
    parser.add_argument("--out", type=Path, help="also write the table here")
    args = parser.parse_args(argv)
    text = (
        f"Entropy of the uniform policy over MiniGrid's 7 actions: ln 7 = {UNIFORM_ENTROPY:.3f}. Mean ± std over "
        "the seeds; 'half': the first report at or past half the run's reports.\n\n" + table(args.reproduction)
    )
    print(text)
    if args.out:
        args.out.write_text(text, encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
