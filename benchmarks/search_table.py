"""The record of an Optuna search: every sampled point, how its seeds ended, the settings' importance, a figure.

Reads a search's experiment directory written by ``soc-rllib tune`` (or the copy
``soc-rllib report DIR --copy-to`` keeps, which is what a search carried over
several sessions is read from; the runs of a carried search under ``carried/``
count like the others) and writes a Markdown table, one row per point, best
first:

    python benchmarks/search_table.py results/search_doorkey_soc --target 0.8 \\
        --out benchmarks/results/search/search_doorkey_soc.md --figure benchmarks/results/search/search_doorkey_soc.png

A point's objective is the mean over its seeds of each run's last reported
objective, what TPE learnt from (Tune's ``Repeater``); a point some seed of
which has not ended (running, or interrupted) is listed but not ranked. A run ends at its
budget, at ``stop_at_return`` or where ASHA stopped it, so objectives of points
stopped at different rungs are AUCs over different spans: a ranking of what
TPE saw, not of what each point would reach. Importance is Optuna's PED-ANOVA
(its default quantiles: which settings tell the best tenth of the ranked points
from the rest; fANOVA would need scikit-learn), each objective as it stands.
"""

from __future__ import annotations

import argparse
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from soc_rllib.experiments import result_keys as keys
from soc_rllib.experiments.metrics import first_at_or_above
from soc_rllib.experiments.report import SPEC_FILE, TrialRun, load_experiment, mean_of_last, runs_by_point
from soc_rllib.experiments.trials import short

MIN_POINTS_FOR_IMPORTANCE = 4
"""On fewer ranked points an importance says nothing; below this the table says so."""


@dataclass(frozen=True)
class Point:
    """One sampled point of the search: its settings and its run on each seed."""

    settings: dict[str, Any]
    runs: dict[int, TrialRun]
    ended: dict[int, bool]
    objective_key: str

    @property
    def started(self) -> float:
        """When its first run first reported (the order TPE sampled in, as near as the results tell)."""
        stamps = [float(run.records[0].get("timestamp", math.inf)) for run in self.runs.values() if run.records]
        return min(stamps, default=math.inf)

    def ranked(self, seeds: list[int]) -> bool:
        return set(self.runs) == set(seeds) and all(self.ended.values())

    @property
    def objective(self) -> float:
        return mean_of_last(list(self.runs.values()), self.objective_key)


def search_points(experiment_dir: Path) -> tuple[list[Point], dict[str, Any]]:
    """(the points, best first among the ranked, then the rest; the stored plan) of a search directory."""
    stored = json.loads((experiment_dir / SPEC_FILE).read_text(encoding="utf-8"))
    search = stored.get("search")
    if not search or search.get("algorithm") != "optuna":
        raise SystemExit(f"{experiment_dir}: not an Optuna search (its {SPEC_FILE} stores no Optuna search)")
    experiment = load_experiment(experiment_dir)
    ended = {id(run) for run in experiment.ended_runs()}
    points = [
        Point(json.loads(key), runs, {seed: id(run) in ended for seed, run in runs.items()}, search["objective"])
        for key, runs in runs_by_point(experiment.runs).items()
    ]
    seeds = sorted({int(trial["seed"]) for trial in stored["trials"]})
    ranked = sorted((p for p in points if p.ranked(seeds)), key=lambda p: -p.objective)
    rest = sorted((p for p in points if not p.ranked(seeds)), key=lambda p: p.started)
    return ranked + rest, {**stored, "seeds": seeds}


def how_it_ended(run: TrialRun, ended: bool, budget: float) -> str:
    reached = run.last_env_steps
    if not run.env_steps.size:
        return "no results yet"
    if not ended:
        return f"not ended at {reached / 1000:.0f}k"
    return "budget" if reached >= budget else f"stopped at {reached / 1000:.0f}k"


def steps_to(run: TrialRun, target: float) -> str:
    index = first_at_or_above(run.eval_return, target)
    return "—" if index is None else f"{run.env_steps[index] / 1000:.0f}k"


def importance(points: list[Point], space: dict[str, dict[str, list]]) -> dict[str, float]:
    """PED-ANOVA importance of each searched setting for the objective, over the ranked points."""
    import warnings

    import optuna
    from ray.tune.search.optuna import OptunaSearch

    from soc_rllib.experiments.runner import _distribution

    distributions = OptunaSearch.convert_search_space({key: _distribution(dist) for key, dist in space.items()})
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = optuna.create_study(direction="maximize")
    for point in points:
        study.add_trial(
            optuna.trial.create_trial(params=point.settings, distributions=distributions, value=point.objective)
        )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        evaluator = optuna.importance.PedAnovaImportanceEvaluator()
        return optuna.importance.get_param_importances(study, evaluator=evaluator)


def search_table(experiment_dir: Path, target: float) -> tuple[str, list[Point], dict[str, Any]]:
    points, stored = search_points(experiment_dir)
    search, seeds, budget = stored["search"], stored["seeds"], float(stored["budget_env_steps"])
    ranked = [point for point in points if point.ranked(seeds)]
    space = list(search["space"])
    lines = [
        f"### {stored['name']}",
        "",
        (
            f"{len(ranked)} of {search['num_samples']} points ended on every seed ({', '.join(map(str, seeds))}); "
            f"{len(points) - len(ranked)} not (listed last, not ranked). Budget {budget:,.0f} env steps, "
            f"objective `{search['objective']}` (mean over the seeds of each run's last report), "
            f"scheduler {search['scheduler']}."
        ),
        "",
        "| rank | objective | "
        + " | ".join(f"seed {seed}: end, V, to {target:g}" for seed in seeds)
        + " | "
        + " | ".join(space)
        + " |",
        "|" + "---|" * (2 + len(seeds) + len(space)),
    ]
    for rank, point in enumerate(points, start=1):
        cells = [str(rank) if point.ranked(seeds) else "—", f"{point.objective:.3f}"]
        for seed in seeds:
            run = point.runs.get(seed)
            cells.append(
                "not run"
                if run is None
                else f"{how_it_ended(run, point.ended[seed], budget)}, {run.last(keys.EVAL_RETURN):.2f}, "
                f"{steps_to(run, target)}"
            )
        cells += [short(point.settings.get(key, "—")) for key in space]
        lines.append("| " + " | ".join(cells) + " |")
    lines.append("")
    if len(ranked) >= MIN_POINTS_FOR_IMPORTANCE:
        scores = importance(ranked, search["space"])
        lines.append(
            f"PED-ANOVA importance over the {len(ranked)} ranked points: "
            + ", ".join(f"{key} {value:.2f}" for key, value in scores.items())
            + "."
        )
    else:
        lines.append(f"No importance: {len(ranked)} ranked points (at least {MIN_POINTS_FOR_IMPORTANCE} needed).")
    return "\n".join(lines) + "\n", points, stored


def write_figure(points: list[Point], stored: dict[str, Any], path: Path) -> None:
    """Each ranked point's objective in the order it was sampled, and the best so far."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    seeds, budget = stored["seeds"], float(stored["budget_env_steps"])
    ranked = sorted((p for p in points if p.ranked(seeds)), key=lambda p: p.started)
    objectives = np.array([p.objective for p in ranked])
    full = np.array([all(run.last_env_steps >= budget for run in p.runs.values()) for p in ranked], dtype=bool)
    order = np.arange(1, len(ranked) + 1)
    figure, axis = plt.subplots(figsize=(6, 3.5))
    axis.scatter(order[full], objectives[full], label="every seed at its budget")
    axis.scatter(order[~full], objectives[~full], marker="x", label="a seed stopped by the scheduler")
    if len(ranked):
        axis.step(order, np.maximum.accumulate(objectives), where="post", color="grey", label="best so far")
    axis.set_xlabel("point, in the order sampled")
    axis.set_ylabel(stored["search"]["objective"])
    axis.set_title(stored["name"])
    axis.legend(fontsize="small")
    figure.tight_layout()
    figure.savefig(path, dpi=120)
    plt.close(figure)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("experiment", type=Path, help="the search's experiment directory, or its collected copy")
    parser.add_argument("--target", type=float, default=0.8, help="the return whose first evaluation is reported")
    parser.add_argument("--out", type=Path, help="write the table to this Markdown file (default: print)")
    parser.add_argument("--figure", type=Path, help="write the figure of the search to this PNG")
    args = parser.parse_args()
    text, points, stored = search_table(args.experiment, args.target)
    if args.out:
        args.out.write_text(text)
    if args.figure:
        write_figure(points, stored, args.figure)
    print(text)


if __name__ == "__main__":
    main()
