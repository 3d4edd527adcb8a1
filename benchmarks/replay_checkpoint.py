"""Checkpoint size of SOC with a 100,000-step MiniGrid replay buffer, with and without the buffer.

As in ``replay_memory.py``, real episodes (sampled by SOC's EnvRunner, with
every stored option and recurrent state) are sampled once and added again
under new episode ids until the buffer holds ``--steps`` steps. Then the
algorithm is saved with ``store_buffer_in_checkpoints`` on (the default) and
off, and restored once. Writes ``benchmarks/results/replay_checkpoint.md``.

    python benchmarks/replay_checkpoint.py [--steps 100000]
"""

from __future__ import annotations

import argparse
import copy
import math
import tempfile
import time
import uuid
from pathlib import Path

import ray

from soc_rllib import SOC, SOCConfig

ENV = "MiniGrid-DoorKey-6x6-v0"


def size_mib(directory: Path) -> float:
    return sum(path.stat().st_size for path in directory.rglob("*") if path.is_file()) / 2**20


def filled_algorithm(store_buffer: bool, steps: int, seed_steps: int):
    config = (
        SOCConfig()
        .environment(ENV)
        .env_runners(num_env_runners=0)  # the seed episodes come from the local EnvRunner
        .training(replay_buffer_config={"capacity": steps}, store_buffer_in_checkpoints=store_buffer)
    )
    algo = config.build_algo()
    seed_episodes = algo.env_runner.sample(num_timesteps=seed_steps, random_actions=False)
    sampled = sum(len(e) for e in seed_episodes)
    for _ in range(math.ceil(steps / sampled)):
        copies = []
        for episode in seed_episodes:
            clone = copy.deepcopy(episode)
            clone.id_ = uuid.uuid4().hex
            copies.append(clone)
        algo.local_replay_buffer.add(copies)
    return algo


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=100_000)
    parser.add_argument("--seed-steps", type=int, default=10_000, help="real steps sampled, then replicated")
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "results" / "replay_checkpoint.md")
    args = parser.parse_args()

    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    rows = []
    with tempfile.TemporaryDirectory() as scratch:
        for store_buffer in (True, False):
            algo = filled_algorithm(store_buffer, args.steps, args.seed_steps)
            stored = algo.local_replay_buffer.get_num_timesteps()
            path = Path(scratch) / f"buffer_{store_buffer}"
            started = time.perf_counter()
            algo.save_to_path(path)
            save_s = time.perf_counter() - started
            algo.stop()
            started = time.perf_counter()
            restored = SOC.from_checkpoint(path)
            restore_s = time.perf_counter() - started
            restored_steps = restored.local_replay_buffer.get_num_timesteps()
            restored.stop()
            rows.append((store_buffer, stored, size_mib(path), save_s, restore_s, restored_steps))
    lines = [
        f"# Checkpoint size: SOC on {ENV} with a {args.steps:,}-step replay buffer",
        "",
        (
            "Each stored step keeps the uint8 7x7x3 image, the action, reward, the option, beta flags and the "
            f"module state; the buffer is filled from {args.seed_steps:,} real steps added again under new ids. "
            "Save and restore times are on the project's two-core machine under load (other runs busy)."
        ),
        "",
        "| `store_buffer_in_checkpoints` | steps in buffer | checkpoint (MiB) | save (s) | restore (s) | steps restored |",
        "|---|---|---|---|---|---|",
        *(
            f"| {store} | {stored:,} | {mib:.1f} | {save_s:.1f} | {restore_s:.1f} | {restored:,} |"
            for store, stored, mib, save_s, restore_s, restored in rows
        ),
    ]
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
