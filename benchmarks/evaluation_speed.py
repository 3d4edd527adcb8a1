"""Seconds of one counted evaluation on MiniGrid-DoorKey-6x6: 8 envs against one env per counted episode.

The experiments evaluate every 10,000 env steps on 20 counted episodes; before an
agent solves DoorKey-6x6 most of them run to its 360-step limit, and the
evaluation took 18-21% of a time-to-solve run's seconds (``time_to_solve_rerun``).
On 8 envs each env plays 2-3 of the 20 episodes one after the other; on 20 envs
each plays one, and the evaluation takes as many vector steps as its longest
episode. Each row builds both algorithms (untrained, seed 0), then times their
``evaluate()`` in alternation, ``--repeats`` times, so both see the same machine.

    python benchmarks/evaluation_speed.py [--rows SOC,OC,PPO-LSTM-MiniGrid] [--repeats 5]
"""

from __future__ import annotations

import argparse
import platform
import time
from pathlib import Path

import numpy as np
import ray
import torch

from soc_rllib import OCConfig, PPOLSTMMiniGridConfig, SOCConfig
from soc_rllib.experiments.evaluation import counted_evaluation

ENV = "MiniGrid-DoorKey-6x6-v0"
EPISODES = 20
FORMER_ENVS = 8  # the evaluation EnvRunner's envs before: as many as a training EnvRunner's
ROWS = {
    "SOC": lambda: SOCConfig.from_preset("minigrid-doorkey").environment(ENV),
    "OC": lambda: OCConfig.from_preset("minigrid-doorkey").environment(ENV),
    "PPO-LSTM-MiniGrid": lambda: PPOLSTMMiniGridConfig().environment(ENV),
}


def evaluating_algo(row: str, num_envs: int | None):
    config = ROWS[row]().debugging(seed=0)
    return counted_evaluation(config, EPISODES, interval=10**9, num_envs=num_envs).build_algo()


def timed_evaluation(algo) -> dict[str, float]:
    started = time.perf_counter()
    results = algo.evaluate()["env_runners"]
    return {
        "seconds": time.perf_counter() - started,
        "env_steps": float(results["num_env_steps_sampled"]),
        "episode_len": float(results["episode_len_mean"]),
    }


def measure(row: str, repeats: int) -> dict[str, list[dict[str, float]]]:
    sides = {"8 envs": FORMER_ENVS, "one per episode": None}
    algos = {side: evaluating_algo(row, num_envs) for side, num_envs in sides.items()}
    runs: dict[str, list[dict[str, float]]] = {side: [] for side in sides}
    for _ in range(repeats):
        for side, algo in algos.items():
            runs[side].append(timed_evaluation(algo))
    for algo in algos.values():
        algo.stop()
    return runs


def table(measured: dict[str, dict[str, list[dict[str, float]]]], repeats: int, machine: str) -> str:
    lines = [
        f"# One counted evaluation of {EPISODES} episodes on {ENV}: 8 envs against one env per episode",
        "",
        f"Untrained policies (seed 0), sampled actions; {repeats} evaluations per side in alternation, one process, "
        f"one torch thread; {platform.processor() or platform.machine()}, {torch.__version__}. "
        f"Command: `python benchmarks/evaluation_speed.py --repeats {repeats}`."
        + (f" Machine: {machine}." if machine else ""),
        "",
        "| row | side | seconds per evaluation (mean ± std) | env steps sampled | mean episode length | over 8 envs' |",
        "|---|---|---|---|---|---|",
    ]
    for row, runs in measured.items():
        former = np.mean([run["seconds"] for run in runs["8 envs"]])
        for side, side_runs in runs.items():
            seconds = [run["seconds"] for run in side_runs]
            steps = np.mean([run["env_steps"] for run in side_runs])
            length = np.mean([run["episode_len"] for run in side_runs])
            lines.append(
                f"| {row} | {side} | {np.mean(seconds):.2f} ± {np.std(seconds):.2f} | {steps:,.0f} | {length:.0f} "
                f"| {np.mean(seconds) / former:.2f} |"
            )
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rows", default=",".join(ROWS))
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--machine", default="", help="what else the machine ran, written into the table")
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "results" / "evaluation_speed.md")
    args = parser.parse_args()
    rows = args.rows.split(",")
    unknown = sorted(set(rows) - set(ROWS))
    if unknown:
        parser.error(f"unknown rows {unknown}; known: {sorted(ROWS)}")
    torch.set_num_threads(1)
    ray.init(num_cpus=2, include_dashboard=False)
    measured = {row: measure(row, args.repeats) for row in rows}
    ray.shutdown()
    args.out.write_text(table(measured, args.repeats, args.machine))
    print(args.out.read_text())


if __name__ == "__main__":
    main()
