"""Does training change which mechanisms an SOC option reads? W^P's top-k at initialisation against the end.

SOC's option-attention core gives each option ``omega`` the scores ``softmax(W^P[omega])`` over the K
mechanisms and makes the top-k of them active (thesis eq. 3.21). W^P is trained, but only through the
scores of the active mechanisms; an inactive one's logit moves only through the softmax's normalisation.
This script asks whether that ever changes an option's active set. For every complete SOC run of an
experiment directory written by ``soc-rllib tune``, it rebuilds the run's Algorithm from the run's own
trial (the same config and seed, so the same initial weights) and compares each option's active set
there with the one in the run's last checkpoint. Beside each run, the correlation between the rebuilt and
the final weights of the value projection W^V: near 0 would mean the rebuild did not draw the run's
initial weights, and the comparison would say nothing.

    python benchmarks/mechanism_membership.py results/study_division_init \\
        --out benchmarks/results/mechanism_membership.md --json benchmarks/results/mechanism_membership.json

Several directories may be given; the tables of all of them go to one file. OC and JointP runs (no
option-specific row of W^P) and complete runs without a checkpoint (carried over from an earlier piece)
are left out. A run with ``reset_interval_env_steps`` is compared with its first initialisation.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import torch
from ray.rllib.core import DEFAULT_MODULE_ID

from soc_rllib.experiments.report import load_experiment
from soc_rllib.experiments.report.loading import PARAMS_FILE, TrialRun
from soc_rllib.experiments.trials import Trial

OPTION_TABLE = "option_table"
"""The name (suffix) of W^P among the module's parameters: ``[num_options, num_mechanisms]``, or one row (JointP)."""
VALUE_PROJECTION = "value_proj.weight"
"""W^V, whose rebuilt and final weights tell whether the rebuild drew the run's initial weights."""


def active_sets(table: torch.Tensor, top_k: int) -> list[list[int]]:
    """Each row's top-k mechanisms, ascending: which mechanisms the option reads."""
    return torch.topk(table, top_k, dim=-1).indices.sort(dim=-1).values.tolist()


def selection_margins(table: torch.Tensor, top_k: int) -> list[float]:
    """Per row, the k-th largest logit minus the (k+1)-th: how far the last active mechanism leads the first inactive one.

    Infinite when every mechanism is active (no inactive one to lead).
    """
    if top_k >= table.shape[-1]:
        return [float("inf")] * table.shape[0]
    ordered = torch.sort(table, dim=-1, descending=True).values
    return (ordered[:, top_k - 1] - ordered[:, top_k]).tolist()


def compare_tables(initial: torch.Tensor, final: torch.Tensor, top_k: int) -> list[dict[str, Any]]:
    """Per option (row of W^P): its active set at the start and the end, whether it changed, and the margins."""
    if initial.shape != final.shape:
        raise ValueError(f"W^P tables differ in shape: {tuple(initial.shape)} and {tuple(final.shape)}")
    start, end = active_sets(initial, top_k), active_sets(final, top_k)
    return [
        {
            "option": row,
            "initial": start[row],
            "final": end[row],
            "changed": start[row] != end[row],
            "initial_margin": initial_margin,
            "final_margin": final_margin,
            "largest_logit_change": float((final[row] - initial[row]).abs().max()),
        }
        for row, (initial_margin, final_margin) in enumerate(
            zip(selection_margins(initial, top_k), selection_margins(final, top_k), strict=True)
        )
    ]


def named_tensor(state: dict[str, torch.Tensor], suffix: str) -> torch.Tensor | None:
    """The one entry of a module's ``state_dict`` whose name ends in ``suffix``; None if there is none."""
    found = [tensor for name, tensor in state.items() if name.endswith(suffix)]
    if len(found) > 1:
        raise ValueError(f"{len(found)} entries end in {suffix!r}; expected one")
    return torch.as_tensor(found[0]).detach().clone() if found else None


def initial_weights(run: TrialRun, eval_episodes: int):
    """The run's config and its Learner's module weights as its Algorithm builds them, before any update."""
    from soc_rllib.algorithms.threads import set_learner_threads
    from soc_rllib.experiments.trial_config import build_algorithm_config

    params = json.loads((run.directory / PARAMS_FILE).read_text(encoding="utf-8"))
    config = build_algorithm_config(
        Trial.from_dict(run.trial),
        resources=params["run"]["resources"],
        eval_episodes=eval_episodes,
        eval_explore=params["run"].get("eval_explore", True),
        sampled=params.get("search"),
    )
    set_learner_threads(config)
    algo = config.build_algo()
    try:
        (result,) = algo.learner_group.foreach_learner(lambda learner: learner.module[DEFAULT_MODULE_ID].state_dict())
        return config, result.get()
    finally:
        algo.stop()


def membership_of_run(run: TrialRun, eval_episodes: int) -> dict[str, Any] | None:
    """The run's per-option comparison; None for a run without option-specific mechanisms (OC, JointP)."""
    from soc_rllib.analysis.checkpoint import inspect_checkpoint, load_module

    config, start = initial_weights(run, eval_episodes)
    initial = named_tensor(start, OPTION_TABLE)
    if initial is None or initial.shape[0] == 1:
        return None
    end = load_module(inspect_checkpoint(run.checkpoint)).state_dict()
    final = named_tensor(end, OPTION_TABLE)
    before, after = named_tensor(start, VALUE_PROJECTION), named_tensor(end, VALUE_PROJECTION)
    correlation = float(torch.corrcoef(torch.stack([before.flatten(), after.flatten()]))[0, 1])
    return {
        "row": run.algorithm,
        "seed": run.seed,
        "top_k": config.top_k,
        "num_mechanisms": config.num_mechanisms,
        "checkpoint": str(run.checkpoint),
        "value_projection_correlation": correlation,
        "options": compare_tables(initial, final, config.top_k),
    }


def table(name: str, records: list[dict[str, Any]]) -> list[str]:
    lines = [
        f"### {name}",
        "",
        (
            "| row | seed | option | active at the start | at the end | changed | margin k / k+1, start / end "
            "| largest logit change | W^V correlation (start, end) |"
        ),
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for record in records:
        for option in record["options"]:
            lines.append(
                f"| {record['row']} | {record['seed']} | {option['option']} | {option['initial']} | {option['final']} "
                f"| {'**yes**' if option['changed'] else 'no'} "
                f"| {option['initial_margin']:.2f} / {option['final_margin']:.2f} "
                f"| {option['largest_logit_change']:.2f} | {record['value_projection_correlation']:.2f} |"
            )
    return [*lines, ""]


def summary(records: list[dict[str, Any]]) -> str:
    options = [option for record in records for option in record["options"]]
    changed = sum(option["changed"] for option in options)
    runs_changed = sum(any(option["changed"] for option in record["options"]) for record in records)
    return f"{changed} of {len(options)} options changed their active set, in {runs_changed} of {len(records)} runs."


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("experiments", nargs="+", type=Path, help="experiment directories of soc-rllib tune")
    parser.add_argument("--out", type=Path, required=True, help="the Markdown tables")
    parser.add_argument("--json", type=Path, help="every run's numbers")
    args = parser.parse_args()

    import ray

    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    lines, every = ["# Which mechanisms SOC's options read: at initialisation and at the end", ""], []
    for directory in args.experiments:
        experiment = load_experiment(directory)
        eval_episodes = json.loads((directory / "experiment_spec.json").read_text())["eval_episodes"]
        records, skipped = [], []
        for run in sorted(experiment.complete_runs(), key=lambda run: (run.algorithm, run.seed)):
            if run.checkpoint is None:  # a run carried over from an earlier piece keeps only its results
                skipped.append(f"{run.algorithm} seed {run.seed}")
                continue
            record = membership_of_run(run, eval_episodes)
            if record is not None:
                records.append({"experiment": experiment.name, **record})
                print(f"{experiment.name} {record['row']} seed {record['seed']}: done", flush=True)
        lines += table(experiment.name, records)
        lines += [summary(records), ""]
        if skipped:
            lines += [f"Complete runs without a checkpoint, not compared: {', '.join(skipped)}.", ""]
        every += records
    lines += ["All: " + summary(every), ""]
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text("\n".join(lines))
    if args.json:
        args.json.write_text(json.dumps(every, indent=1))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
