"""Peak memory of SOC training with 1,000,000 MiniGrid steps in its replay buffer.

Filling a buffer by sampling a million steps takes most of an hour on two
cores, so real episodes (sampled by SOC's EnvRunner, with every stored option
and recurrent state) are sampled once and added again under new episode ids
until the buffer holds ``--steps`` steps; then the algorithm trains a few
iterations. Writes ``benchmarks/results/replay_memory.md``.

    python benchmarks/replay_memory.py [--steps 1000000]
"""

from __future__ import annotations

import argparse
import copy
import math
import resource
import time
import uuid
from pathlib import Path

import ray

from soc_rllib import SOCConfig

ENV = "MiniGrid-DoorKey-6x6-v0"


def rss_gib() -> float:
    with open("/proc/self/status") as status:
        line = next(line for line in status if line.startswith("VmRSS"))
    return int(line.split()[1]) / 2**20


def peak_rss_gib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=1_000_000)
    parser.add_argument("--seed-steps", type=int, default=10_000, help="real steps sampled, then replicated")
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "results" / "replay_memory.md")
    args = parser.parse_args()

    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    config = (
        SOCConfig()
        .environment(ENV)
        .env_runners(num_env_runners=0)  # the seed episodes come from the local EnvRunner
        .training(replay_buffer_config={"capacity": args.steps}, num_steps_sampled_before_learning_starts=0)
    )
    algo = config.build_algo()
    baseline = rss_gib()
    seed_episodes = algo.env_runner.sample(num_timesteps=args.seed_steps, random_actions=False)
    seed_steps = sum(len(e) for e in seed_episodes)
    buffer = algo.local_replay_buffer
    start = time.perf_counter()
    # A full buffer evicts as it is added to, so count the additions, not its size.
    for _ in range(math.ceil(args.steps / seed_steps)):
        copies = []
        for episode in seed_episodes:
            clone = copy.deepcopy(episode)
            clone.id_ = uuid.uuid4().hex
            copies.append(clone)
        buffer.add(copies)
    filled = rss_gib()
    for _ in range(2):
        algo.train()
    trained = rss_gib()
    algo.stop()
    lines = [
        f"# Replay memory: SOC on {ENV}",
        "",
        (
            f"Buffer holds {buffer.get_num_timesteps():,} steps (capacity {args.steps:,}); each step keeps the uint8 "
            "7x7x3 image, the action, reward, the option, beta flags and the module state (option, both critic "
            f"LSTM trunks, the RIM mechanisms). Filled in {time.perf_counter() - start:.0f} s from "
            f"{args.seed_steps:,} real steps."
        ),
        "",
        "| moment | resident memory (GiB) |",
        "|---|---|",
        f"| algorithm built | {baseline:.2f} |",
        f"| buffer full | {filled:.2f} |",
        f"| after 2 training iterations | {trained:.2f} |",
        f"| peak (ru_maxrss) | {peak_rss_gib():.2f} |",
        "",
        f"Per stored step: {(filled - baseline) * 2**30 / buffer.get_num_timesteps():.0f} bytes.",
    ]
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
