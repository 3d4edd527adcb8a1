"""The Four Rooms transfer study's numbers: episodes to learn and to recover, the figure, where options end.

Reads an experiment of ``tune_configs/planned/study_four_rooms_transfer.yaml`` (``soc-rllib tune``'s directory, or its
kept copy; the maps need the trials' checkpoints) and applies the rule of
``benchmarks/results/four_rooms_transfer.md``:

* a trial has learned a task at the first report on that task whose ``train_episode_len`` (RLlib's mean over the
  latest training episodes) is at most ``--factor`` times the optimal policy's mean episode length for that
  task's goal (``expected_steps_to_goal``, from a start drawn uniformly among the other cells); episodes to learn
  count from the trial's start, episodes to recover from the change; a trial that never gets there counts at the
  episodes it had at its budget (censored, and counted as such);
* per row mean ± std over seeds, and Welch's p of each option-critic row against each flat row;
* the figure: steps per episode against training episodes, each row's mean over seeds on a common episode grid;
* per option, beta over the grid (``--map-episodes`` sampled episodes of each trial's last checkpoint on the
  task after the change): mean beta of the option in use at each cell, and the share of its terminations that
  fire in a hallway or a cell next to one.

    python benchmarks/four_rooms_transfer.py /work/results/study_four_rooms_transfer \\
        --out benchmarks/results/four_rooms_transfer/results.md --json benchmarks/results/four_rooms_transfer/results.json
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from soc_rllib.envs import make_env
from soc_rllib.envs.four_rooms import HALLWAYS, OPEN, FourRoomsEnv, expected_steps_to_goal, open_cells
from soc_rllib.experiments import result_keys as keys
from soc_rllib.experiments.metrics import welch_p_value
from soc_rllib.experiments.report import load_experiment

FACTOR = 2.0
OPTION_ROWS = ("SOC", "OC")
FLAT_ROWS = ("A2C", "PPO")
NEAR_HALLWAYS = set(HALLWAYS) | {cell for hallway in HALLWAYS for cell in FourRoomsEnv.empty_neighbours(hallway)}


def optimal_episode_length(goal) -> float:
    """An optimal policy's mean steps per episode, the start drawn uniformly among the cells but the goal."""
    steps = expected_steps_to_goal(tuple(goal))
    return float(np.mean([value for cell, value in steps.items() if cell != tuple(goal)]))


def goals_of(trial: dict) -> list[tuple[int, int]]:
    """Each task's goal: the env_config's (the env's default, the east hallway, when it names none), in order."""
    default = FourRoomsEnv().goal
    first = tuple(trial["env_config"].get("goal", default))
    return [first, *(tuple(change["env_config"].get("goal", default)) for change in trial.get("env_schedule", []))]


def episodes_to_learn(records: list[dict], task: int, threshold: float, since: float) -> tuple[float, bool]:
    """Training episodes from ``since`` to the first report on ``task`` at or below ``threshold`` steps per
    episode; (episodes at the last report - since, False) when none is."""
    on_task = [
        r for r in records if r.get(keys.TASK) == task and math.isfinite(r.get(keys.TRAIN_EPISODE_LEN, math.nan))
    ]
    for record in on_task:
        if record[keys.TRAIN_EPISODE_LEN] <= threshold:
            return record[keys.EPISODES] - since, True
    return (records[-1][keys.EPISODES] - since) if records else math.nan, False


def run_numbers(run, factor: float) -> dict:
    records = list(run.records)
    goals = goals_of(run.trial)
    thresholds = [factor * optimal_episode_length(goal) for goal in goals]
    learned, learned_ok = episodes_to_learn(records, 0, thresholds[0], 0)
    changed = next((r[keys.TASK_CHANGED_AT_EPISODES] for r in reversed(records) if r.get(keys.TASK) == 1), math.nan)
    if math.isfinite(changed):
        recovered, recovered_ok = episodes_to_learn(records, 1, thresholds[1], changed)
    else:
        recovered, recovered_ok = math.nan, False
    return {
        "seed": run.seed,
        "episodes_to_learn": learned,
        "learned": learned_ok,
        "changed_at_episodes": changed,
        "episodes_to_recover": recovered,
        "recovered": recovered_ok,
        "thresholds": thresholds,
    }


def mean_std(values: list[float]) -> str:
    finite = [v for v in values if math.isfinite(v)]
    if not finite:
        return "—"
    std = np.std(finite, ddof=1) if len(finite) > 1 else float("nan")
    return f"{np.mean(finite):,.0f} ± {std:,.0f}"


def curve_figure(groups: dict[str, list], path: Path, changed_at: float) -> None:
    grid = np.linspace(0, max(r[keys.EPISODES] for runs in groups.values() for run in runs for r in run.records), 200)
    figure, axis = plt.subplots(figsize=(8, 4.5))
    for label, runs in groups.items():
        curves = []
        for run in runs:
            points = [
                (r[keys.EPISODES], r[keys.TRAIN_EPISODE_LEN])
                for r in run.records
                if math.isfinite(r.get(keys.TRAIN_EPISODE_LEN, math.nan))
            ]
            if len(points) > 1:
                episodes, lengths = zip(*points, strict=True)
                curves.append(np.interp(grid, episodes, lengths, right=np.nan))
        if curves:
            axis.plot(grid, np.nanmean(curves, axis=0), label=f"{label} (n={len(curves)})")
    axis.axvline(changed_at, color="grey", linestyle="--", linewidth=1, label="goal moves")
    axis.set_yscale("log")
    axis.set_xlabel("training episodes")
    axis.set_ylabel("steps per episode (mean of the latest episodes)")
    axis.legend(fontsize=8)
    axis.grid(alpha=0.3)
    figure.tight_layout()
    figure.savefig(path, dpi=120)
    plt.close(figure)


def termination_map(run, episodes: int, seed: int) -> dict | None:
    """Mean beta of the option in use at each cell, and each option's terminations near hallways, or None."""
    from soc_rllib.analysis.checkpoint import inspect_checkpoint, load_module
    from soc_rllib.analysis.rollout import run_episodes

    checkpoints = sorted(run.directory.glob("checkpoint_*"))
    if not checkpoints:
        return None
    module = load_module(inspect_checkpoint(checkpoints[-1]))
    env_config = (run.trial.get("env_schedule") or [{"env_config": run.trial["env_config"]}])[-1]["env_config"]
    env = make_env("FourRooms-v0", env_config)
    try:
        rollout = run_episodes(module, env, episodes, seed=seed, explore=True)
    finally:
        env.close()
    cells = open_cells()
    num_options = module.num_options
    beta_sum = np.zeros((num_options, *OPEN.shape))
    visits = np.zeros((num_options, *OPEN.shape))
    fired_near, fired = np.zeros(num_options), np.zeros(num_options)
    for t in range(1, rollout.num_steps):
        if rollout.episode[t] != rollout.episode[t - 1]:
            continue  # beta at an episode's first step judges no option
        option, cell = int(rollout.option[t - 1]), cells[int(np.argmax(rollout.obs[t]))]
        beta_sum[option][cell] += rollout.beta[t]
        visits[option][cell] += 1
        if rollout.beta_fired[t]:
            fired[option] += 1
            fired_near[option] += cell in NEAR_HALLWAYS
    with np.errstate(invalid="ignore"):
        mean_beta = np.where(visits > 0, beta_sum / np.maximum(visits, 1), np.nan)
    return {
        "mean_beta": mean_beta,
        "terminations": fired.tolist(),
        "near_hallway_share": [float(n / f) if f else math.nan for n, f in zip(fired_near, fired, strict=True)],
        "near_hallway_cells_share": len(NEAR_HALLWAYS) / len(cells),
    }


def map_figure(maps: dict[str, dict], path: Path) -> None:
    rows = list(maps)
    columns = max(m["mean_beta"].shape[0] for m in maps.values())
    figure, axes = plt.subplots(len(rows), columns, figsize=(2.2 * columns, 2.3 * len(rows)), squeeze=False)
    for r, label in enumerate(rows):
        betas = maps[label]["mean_beta"]
        for o in range(columns):
            axis = axes[r][o]
            axis.set_xticks([])
            axis.set_yticks([])
            if o >= betas.shape[0]:
                axis.axis("off")
                continue
            shown = np.where(OPEN, betas[o], np.nan)
            axis.imshow(np.where(OPEN, 0.0, 1.0), cmap="Greys", vmin=0, vmax=1)
            image = axis.imshow(shown, cmap="viridis", vmin=0, vmax=1)
            axis.set_title(f"{label}: option {o}", fontsize=7)
    figure.colorbar(image, ax=axes, shrink=0.6, label="mean beta of the option in use")
    figure.savefig(path, dpi=120)
    plt.close(figure)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("experiment_dir", type=Path)
    parser.add_argument("--factor", type=float, default=FACTOR)
    parser.add_argument("--map-episodes", type=int, default=50)
    parser.add_argument("--map-seed", type=int, default=0, help="the seed of the runs whose maps are drawn")
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--json", type=Path, required=True)
    args = parser.parse_args()

    experiment = load_experiment(args.experiment_dir)
    groups: dict[str, list] = {}
    for run in experiment.runs:
        groups.setdefault(run.algorithm, []).append(run)
    numbers = {label: [run_numbers(run, args.factor) for run in runs] for label, runs in groups.items()}
    first = next(iter(numbers.values()))[0]
    changed_at = first["changed_at_episodes"]
    args.out.parent.mkdir(parents=True, exist_ok=True)
    curve_figure(groups, args.out.parent / "steps_per_episode.png", changed_at)

    lines = [
        f"# Four Rooms transfer: {experiment.name}",
        "",
        (
            f"Learned: steps per episode at most {args.factor:g} x the optimal policy's mean "
            f"({first['thresholds'][0]:.1f} steps before the change, {first['thresholds'][1]:.1f} after). Mean ± std "
            "over seeds; a run that never got there counts at its last report (censored: the count is given)."
        ),
        "",
        "| row | n | episodes to learn (learned) | episodes to recover after the change (recovered) |",
        "|---|---|---|---|",
    ]
    for label, rows in numbers.items():
        learn = [row["episodes_to_learn"] for row in rows]
        recover = [row["episodes_to_recover"] for row in rows]
        lines.append(
            f"| {label} | {len(rows)} | {mean_std(learn)} ({sum(r['learned'] for r in rows)}/{len(rows)}) | "
            f"{mean_std(recover)} ({sum(r['recovered'] for r in rows)}/{len(rows)}) |"
        )
    lines += ["", "Welch's p of episodes to recover, each option-critic row against each flat row:", ""]
    flat = [label for label in numbers if label.split()[0] in FLAT_ROWS]
    options = [label for label in numbers if label.split()[0] in OPTION_ROWS]
    lines += ["| row | " + " | ".join(flat) + " |", "|---" * (len(flat) + 1) + "|"]
    for label in options:
        mine = [row["episodes_to_recover"] for row in numbers[label]]
        cells = []
        for other in flat:
            theirs = [row["episodes_to_recover"] for row in numbers[other]]
            cells.append(f"{np.mean(mine) - np.mean(theirs):+,.0f} (p={welch_p_value(mine, theirs):.3f})")
        lines.append(f"| {label} | " + " | ".join(cells) + " |")

    maps = {}
    for label in options:
        run = next((run for run in groups[label] if run.seed == args.map_seed), None)
        found = None if run is None else termination_map(run, args.map_episodes, args.map_seed)
        if found is not None:
            maps[label] = found
    if maps:
        map_figure(maps, args.out.parent / "termination_maps.png")
        share = next(iter(maps.values()))["near_hallway_cells_share"]
        lines += [
            "",
            (
                f"Where options end (seed {args.map_seed}, {args.map_episodes} sampled episodes after the change): "
                f"the share of each option's terminations in a hallway or next to one ({share:.0%} of the cells are):"
            ),
            "",
        ]
        for label, found in maps.items():
            shares = ", ".join(
                f"{s:.0%} of {int(n)}" if math.isfinite(s) else "none"
                for s, n in zip(found["near_hallway_share"], found["terminations"], strict=True)
            )
            lines.append(f"- {label}: {shares}")
    args.out.write_text("\n".join(lines) + "\n")
    for label, found in maps.items():
        found["mean_beta"] = np.where(np.isnan(found["mean_beta"]), None, found["mean_beta"]).tolist()
    args.json.write_text(json.dumps({"runs": numbers, "termination_maps": maps}, indent=1, default=float))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
