"""SOC's Learner on a GPU against the CPU: one update, and training throughput, on MiniGrid-DoorKey-6x6.

Needs a CUDA device; without one it exits with a message. Times SOC's update on
its default batch (64 sequences x 20 steps, replayed from episodes SOC's
EnvRunner sampled) with ``num_gpus_per_learner=1`` and with the CPU Learner
(one torch thread, the default), then trains SOC for ``--seconds`` with each
and reports env steps/s and RLlib's mean update time. ``--write`` appends a
row to ``benchmarks/results/throughput.md`` (a section of its own, which
``benchmarks/throughput.py`` does not keep when it rewrites the file).

    python benchmarks/gpu_learner.py [--seconds 30] [--updates 50] [--write]
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import ray
import torch
from ray.rllib.env.single_agent_env_runner import SingleAgentEnvRunner
from ray.rllib.utils.metrics import (
    ENV_RUNNER_RESULTS,
    LEARNER_UPDATE_TIMER,
    NUM_ENV_STEPS_SAMPLED_LIFETIME,
    TIMERS,
)
from ray.rllib.utils.numpy import convert_to_numpy

from soc_rllib import SOCConfig
from soc_rllib.algorithms.soc.sequence_replay import SequenceEpisodeReplayBuffer
from soc_rllib.algorithms.soc.soc import train_batch
from soc_rllib.envs import make_env

ENV = "MiniGrid-DoorKey-6x6-v0"
SEED_STEPS = 4000
WARMUP_UPDATES = 5
BATCHES = 8
SECTION = "## SOC with a GPU Learner (benchmarks/gpu_learner.py)"
TABLE_HEADER = (
    "| machine | update ms, GPU | update ms, CPU | env steps/s, GPU Learner | env steps/s, CPU Learner "
    "| update ms in training, GPU / CPU |\n|---|---|---|---|---|---|"
)


def soc_config(num_gpus: int):
    return SOCConfig().environment(ENV).learners(num_gpus_per_learner=num_gpus).debugging(seed=0)


def replayed_batches(config) -> list:
    """``BATCHES`` training batches of SOC's default shape, replayed from real episodes."""
    runner = SingleAgentEnvRunner(config=config)
    buffer = SequenceEpisodeReplayBuffer(capacity=SEED_STEPS * 2, seed=0)
    buffer.add(runner.sample(num_timesteps=SEED_STEPS, random_actions=False))
    initial_state = convert_to_numpy(runner.module.get_initial_state())
    runner.stop()
    sequences = config.train_batch_size_per_learner // config.sequence_length
    return [
        train_batch(buffer.sample_sequences(sequences, config.sequence_length, config.burn_in_length, initial_state))
        for _ in range(BATCHES)
    ]


def update_ms(num_gpus: int, batches: list, updates: int) -> float:
    """Milliseconds per ``Learner.update`` on one batch, host-to-device copy included."""
    learner = soc_config(num_gpus).build_learner(env=make_env(ENV))
    timesteps = {NUM_ENV_STEPS_SAMPLED_LIFETIME: 0}
    for batch in batches[:WARMUP_UPDATES]:  # CUDA context, cuDNN's algorithm search, the caching allocator
        learner.update(batch=batch, timesteps=timesteps)
    torch.cuda.synchronize()
    start = time.perf_counter()
    for i in range(updates):
        learner.update(batch=batches[i % len(batches)], timesteps=timesteps)
    torch.cuda.synchronize()
    return 1000 * (time.perf_counter() - start) / updates


def training(num_gpus: int, seconds: float) -> dict[str, float]:
    """Env steps/s and RLlib's update time over ``seconds`` of training after the warm-up."""
    config = soc_config(num_gpus)
    algo = config.build_algo()
    try:

        def sampled(result: dict) -> int:
            return result[ENV_RUNNER_RESULTS][NUM_ENV_STEPS_SAMPLED_LIFETIME]

        result = algo.train()
        while sampled(result) < 2 * config.num_steps_sampled_before_learning_starts:
            result = algo.train()
        start_steps, start = sampled(result), time.perf_counter()
        while time.perf_counter() - start < seconds:
            result = algo.train()
        elapsed = time.perf_counter() - start
        return {
            "steps_per_s": (sampled(result) - start_steps) / elapsed,
            "update_ms": 1000 * result[TIMERS][LEARNER_UPDATE_TIMER],
        }
    finally:
        algo.stop()


def append_row(path: Path, row: str) -> None:
    """Adds ``row`` under this script's section of ``path``, creating the section at the end if needed."""
    text = path.read_text() if path.exists() else ""
    if SECTION not in text:
        text = text.rstrip("\n") + f"\n\n{SECTION}\n\n{TABLE_HEADER}\n"
    path.write_text(text + row + "\n")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=30.0, help="timed training per Learner device")
    parser.add_argument("--updates", type=int, default=50, help="timed updates per Learner device")
    parser.add_argument("--write", action="store_true", help="append a row to --out")
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "results" / "throughput.md")
    args = parser.parse_args()
    if not torch.cuda.is_available():
        cuda = f"built for CUDA {torch.version.cuda}" if torch.version.cuda else "built without CUDA"
        sys.exit(f"{Path(__file__).name} needs a CUDA device, and torch {torch.__version__} ({cuda}) sees none.")

    ray.init(num_cpus=os.cpu_count(), include_dashboard=False, log_to_driver=False)
    batches = replayed_batches(soc_config(0))
    update = {device: update_ms(gpus, batches, args.updates) for device, gpus in (("GPU", 1), ("CPU", 0))}
    print(f"update of one 64x20 batch: GPU {update['GPU']:.1f} ms, CPU {update['CPU']:.1f} ms")
    trained = {device: training(gpus, args.seconds) for device, gpus in (("GPU", 1), ("CPU", 0))}
    for device, r in trained.items():
        print(f"{device} Learner: {r['steps_per_s']:.0f} env steps/s, {r['update_ms']:.1f} ms per update in training")
    ray.shutdown()

    machine = f"{torch.cuda.get_device_name(0)}, {os.cpu_count()} CPUs, torch {torch.__version__}"
    row = (
        f"| {machine} | {update['GPU']:.1f} | {update['CPU']:.1f} | {trained['GPU']['steps_per_s']:.0f} "
        f"| {trained['CPU']['steps_per_s']:.0f} | {trained['GPU']['update_ms']:.1f} / {trained['CPU']['update_ms']:.1f} |"
    )
    print(row)
    if args.write:
        append_row(args.out, row)


if __name__ == "__main__":
    main()
