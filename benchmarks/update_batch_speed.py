"""SOC's training env steps/s with a preset at several batch sizes, the replay ratio held: rows side by side.

An update's cost is about half fixed overhead at the preset's 64 sequences (``soc_speed.md``, "Fewer, larger
updates"), so the same replay ratio in fewer, larger updates trains more env steps per second. Each row builds
SOC from ``--preset`` on ``--env`` with its default EnvRunner set-up and ``train_batch_size_per_learner`` set
to the row's batch, trains until the Learner has started and one iteration more, then times ``--iterations``
training iterations. The rows run in alternation, ``--repeats`` times each, so that all see the same machine.
One update alone at each batch is measured by ``--update-costs``: the same replayed batches of one algorithm,
in alternating rounds. Writes a markdown table to ``--out``.

    python benchmarks/update_batch_speed.py [--batches 1280,2560,5120] [--repeats 3] [--out FILE]
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time
from pathlib import Path

import ray
import torch
from ray.rllib.utils.metrics import NUM_ENV_STEPS_SAMPLED_LIFETIME

from soc_rllib import SOCConfig
from soc_rllib.algorithms.soc.soc import train_batch

REPO = Path(__file__).resolve().parents[1]
TRAINED = "num_transitions_trained_lifetime"


def sampled(result: dict) -> float:
    return result["env_runners"][NUM_ENV_STEPS_SAMPLED_LIFETIME]


def training_speed(preset: str, env: str, batch: int, iterations: int, seed: int) -> dict[str, float]:
    """Env steps/s and replay ratio of ``iterations`` training iterations once the Learner is training."""
    config = SOCConfig.from_preset(preset).environment(env).training(train_batch_size_per_learner=batch)
    algo = config.debugging(seed=seed).build_algo()
    try:
        result = algo.train()
        while not result.get(TRAINED):
            result = algo.train()
        result = algo.train()  # one iteration wholly past the warm-up
        start_sampled, start_trained = sampled(result), result[TRAINED]
        start = time.perf_counter()
        for _ in range(iterations):
            result = algo.train()
        seconds = time.perf_counter() - start
        steps = sampled(result) - start_sampled
        return {"steps_per_s": steps / seconds, "replay_ratio": (result[TRAINED] - start_trained) / steps}
    finally:
        algo.stop()


def update_costs(preset: str, env: str, batches: list[int], rounds: int, seed: int) -> dict[int, list[float]]:
    """ms per update at each batch: one algorithm's replayed batches, ``rounds`` alternating rounds of 10."""
    config = SOCConfig.from_preset(preset).environment(env).env_runners(num_env_runners=0)
    algo = config.debugging(seed=seed).build_algo()
    try:
        while algo.local_replay_buffer.get_num_timesteps() < 2 * config.num_steps_sampled_before_learning_starts:
            algo.train()
        length = config.sequence_length

        def cut(batch: int) -> list:
            return [
                train_batch(
                    algo.local_replay_buffer.sample_sequences(
                        num_sequences=batch // length,
                        sequence_length=length,
                        burn_in_length=config.burn_in_length,
                        initial_state=algo._initial_state,
                    )
                )
                for _ in range(10)
            ]

        data = {batch: cut(batch) for batch in batches}
        costs: dict[int, list[float]] = {batch: [] for batch in batches}
        for round_number in range(rounds + 1):  # round 0 warms every shape up and is not kept
            for batch in batches:
                start = time.perf_counter()
                for number, replayed in enumerate(data[batch]):
                    algo.learner_group.update(
                        batch=replayed,
                        timesteps={NUM_ENV_STEPS_SAMPLED_LIFETIME: 10_000},
                        _no_metrics_reduce=number < len(data[batch]) - 1,
                    )
                if round_number:
                    costs[batch].append((time.perf_counter() - start) / len(data[batch]) * 1000)
        return costs
    finally:
        algo.stop()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--preset", default="minigrid-doorkey")
    parser.add_argument("--env", default="MiniGrid-DoorKey-6x6-v0")
    parser.add_argument("--batches", default="1280,2560,5120", help="train_batch_size_per_learner of each row")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--iterations", type=int, default=6)
    parser.add_argument("--update-rounds", type=int, default=5)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=REPO / "benchmarks" / "results" / "update_batch_speed.md")
    args = parser.parse_args()
    batches = [int(b) for b in args.batches.split(",")]

    torch.set_num_threads(1)  # as a trial's Learner has it (soc_rllib/algorithms/threads.py)
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    runs: dict[int, list[dict[str, float]]] = {batch: [] for batch in batches}
    for repeat in range(args.repeats):
        for batch in batches:
            runs[batch].append(training_speed(args.preset, args.env, batch, args.iterations, args.seed))
            print(f"batch {batch} run {repeat + 1}: {runs[batch][-1]}", flush=True)
    costs = update_costs(args.preset, args.env, batches, args.update_rounds, args.seed)

    length = SOCConfig.from_preset(args.preset).sequence_length
    base = statistics.mean(r["steps_per_s"] for r in runs[batches[0]])
    base_cost = statistics.median(costs[batches[0]])
    lines = [
        "# SOC's training speed at several batch sizes, the replay ratio held (`benchmarks/update_batch_speed.py`)",
        "",
        (
            f"Machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, torch "
            f"{torch.__version__}, one torch thread. `SOCConfig.from_preset('{args.preset}')` on {args.env} with "
            f"its default EnvRunner set-up, `train_batch_size_per_learner` set per row; each run times "
            f"{args.iterations} training iterations after the warm-up, the rows in alternation, {args.repeats} "
            f"runs each. Update cost: one algorithm's replayed batches, {args.update_rounds} alternating rounds of 10 "
            "updates per row."
        ),
        "",
        (
            "| batch (sequences x steps) | env steps/s (runs) | ratio of means | replay ratio (runs) "
            "| ms per update, median (rounds) | update cost ratio |"
        ),
        "|---|---|---|---|---|---|",
    ]
    for batch in batches:
        speeds = [r["steps_per_s"] for r in runs[batch]]
        mean = statistics.mean(speeds)
        cost = statistics.median(costs[batch])
        shown_speeds = ", ".join(f"{s:.0f}" for s in speeds)
        shown_ratios = ", ".join(f"{r['replay_ratio']:.1f}" for r in runs[batch])
        shown_costs = ", ".join(f"{c:.0f}" for c in costs[batch])
        lines.append(
            f"| {batch} ({batch // length} x {length}) | {mean:.0f} ({shown_speeds}) | {mean / base:.2f} "
            f"| {shown_ratios} | {cost:.1f} ({shown_costs}) | {cost / base_cost:.2f} |"
        )
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
