"""How far Q_psi's best option leads the others on the states a trained SOC/OC run visits.

Epsilon-greedy pi_Omega gives the argmax option the same share of every choice whatever its lead, while a
Boltzmann pi_Omega's odds are exp(lead / temperature): the leads size a temperature (options_study.md
section 16). Each trial's last checkpoint is rolled out as ``soc-rllib analyze`` rolls it (sampled, env
seeds 0, 1, ...); Q_psi is the smaller twin on every visited state, as when acting. On DoorKey, per sub-task:
the option Q_psi ranks first on most of its states, on what share of them, and the median lead there. Options
that divide the task are those Q_psi ranks first in different sub-tasks.

    python benchmarks/option_value_leads.py /work/results/study_options_normalised_prior_doorkey/SOC* \\
        --env MiniGrid-DoorKey-6x6-v0 --out benchmarks/results/options_study/option_value_leads.md
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from soc_rllib.analysis.checkpoint import check_spaces, inspect_checkpoint, load_module
from soc_rllib.analysis.rollout import SUBTASKS, option_values, run_episodes
from soc_rllib.envs import make_env


def leads(trial: Path, env_name: str, episodes: int) -> dict[str, float]:
    """Medians over visited states of Q_psi's best-minus-second and best-minus-worst option values."""
    checkpoint = max(trial.glob("checkpoint_*"))
    info = inspect_checkpoint(checkpoint)
    env = make_env(env_name, {})
    try:
        check_spaces(info, env, env_name)
        module = load_module(info)
        rollout = run_episodes(module, env, episodes, seed=0, explore=True, doorkey="DoorKey" in env_name)
    finally:
        env.close()
    q = option_values(module, rollout)
    ordered = np.sort(q, axis=1)[:, ::-1]
    second = ordered[:, 0] - ordered[:, 1]
    by_subtask = {}
    for index, name in enumerate(SUBTASKS):
        states = rollout.subtask == index
        if states.any():
            first = np.bincount(q[states].argmax(axis=1), minlength=q.shape[1])
            by_subtask[name] = {
                "states": int(states.sum()),
                "first_option": int(first.argmax()),
                "first_share": float(first.max() / states.sum()),
                "lead_over_second_median": float(np.median(second[states])),
            }
    return {
        "checkpoint": str(checkpoint),
        "states": int(ordered.shape[0]),
        "lead_over_second_median": float(np.median(second)),
        "lead_over_second_p25": float(np.percentile(second, 25)),
        "lead_over_second_p75": float(np.percentile(second, 75)),
        "lead_over_worst_median": float(np.median(ordered[:, 0] - ordered[:, -1])),
        "by_subtask": by_subtask,
    }


def subtask_cell(row: dict, name: str) -> str:
    """``o1 93%, 0.0090``: the option Q_psi ranks first in the sub-task, on what share of it, the median lead."""
    cell = row["by_subtask"].get(name)
    if cell is None:
        return "-"
    return f"o{cell['first_option']} {cell['first_share']:.0%}, {cell['lead_over_second_median']:.4f}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("trials", nargs="+", type=Path, help="trial directories holding checkpoint_* folders")
    parser.add_argument("--env", required=True)
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--out", type=Path, required=True, help="Markdown table; the JSON goes beside it")
    args = parser.parse_args()

    rows = {trial.name: leads(trial, args.env, args.episodes) for trial in args.trials}
    lines = [
        f"Q_psi leads on {args.env}, {args.episodes} sampled episodes from each trial's last checkpoint.",
        "",
        (
            "| trial | states | best - second: median (p25 / p75) | best - worst: median "
            "| first in Q_psi, share, lead: before key | key held | door open |"
        ),
        "|---|---|---|---|---|---|---|",
    ]
    for name, row in rows.items():
        lines.append(
            f"| {name} | {row['states']} | {row['lead_over_second_median']:.4f} "
            f"({row['lead_over_second_p25']:.4f} / {row['lead_over_second_p75']:.4f}) "
            f"| {row['lead_over_worst_median']:.4f} | " + " | ".join(subtask_cell(row, n) for n in SUBTASKS) + " |"
        )
    args.out.write_text("\n".join(lines) + "\n")
    args.out.with_suffix(".json").write_text(json.dumps(rows, indent=1))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
