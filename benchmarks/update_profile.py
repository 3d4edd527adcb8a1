"""Where one SOC update's time goes: RLlib's ``learner_group.update`` path, the forward, backward and optimisers.

Builds SOC with a preset (default ``minigrid-doorkey`` on DoorKey-6x6, in-process EnvRunner and Learner so that
one profiler sees everything), trains past the warm-up so that the replay buffer holds episodes, cuts
``--updates`` batches as ``SOC.training_step`` does, and times ``learner_group.update`` on them under cProfile
(inclusive CPU time of the stages named in ``STAGES``) and torch.profiler (the ops with the most self CPU time).
Writes a markdown table to ``--out``.

    python benchmarks/update_profile.py [--preset minigrid-doorkey] [--updates 60] [--out FILE]
"""

from __future__ import annotations

import argparse
import cProfile
import platform
import pstats
import time
from pathlib import Path

import torch
from ray.rllib.utils.metrics import NUM_ENV_STEPS_SAMPLED_LIFETIME

from soc_rllib import SOCConfig
from soc_rllib.algorithms.soc.soc import train_batch

REPO = Path(__file__).resolve().parents[1]
# (label, file suffix, function name): inclusive time of each, read off cProfile's table.
STAGES = (
    ("learner_group.update (all)", "learner_group.py", "update"),
    ("learner connector pipeline", "learner_connector_pipeline.py", "__call__"),
    ("batch to tensors (_convert_batch_type)", "torch_learner.py", "_convert_batch_type"),
    ("forward (_forward_train)", "soc_rl_module.py", "_forward_train"),
    ("  target critics (forward_target)", "soc_rl_module.py", "forward_target"),
    ("losses (compute_loss_for_module)", "soc_learner.py", "compute_loss_for_module"),
    ("backward (compute_gradients)", "torch_learner.py", "compute_gradients"),
    ("gradient clipping (postprocess_gradients)", "learner.py", "postprocess_gradients"),
    ("optimiser steps (apply_gradients)", "torch_learner.py", "apply_gradients"),
    ("polyak and metrics (after_gradient_based_update)", "soc_learner.py", "after_gradient_based_update"),
    ("metrics logging (log_value, log_dict)", "metrics_logger.py", "log_value"),
    ("host syncs (Tensor.item)", "~", "<method 'item' of 'torch._C.TensorBase' objects>"),
)


def build(preset: str, env: str | None, seed: int):
    config = SOCConfig.from_preset(preset)
    if env:
        config = config.environment(env)
    return config.env_runners(num_env_runners=0).debugging(seed=seed).build_algo()


def cut_batches(algo, count: int) -> list:
    config = algo.config
    num_sequences = config.train_batch_size_per_learner // config.sequence_length
    return [
        train_batch(
            algo.local_replay_buffer.sample_sequences(
                num_sequences=num_sequences,
                sequence_length=config.sequence_length,
                burn_in_length=config.burn_in_length,
                initial_state=algo._initial_state,
            )
        )
        for _ in range(count)
    ]


def run_updates(algo, batches: list) -> None:
    for number, batch in enumerate(batches):
        algo.learner_group.update(
            batch=batch,
            timesteps={NUM_ENV_STEPS_SAMPLED_LIFETIME: 10_000},
            _no_metrics_reduce=number < len(batches) - 1,
        )


def stage_times(stats: pstats.Stats) -> dict[str, tuple[float, int]]:
    """Inclusive seconds and calls of each stage, summed over the functions that match it."""
    found = {}
    for label, suffix, name in STAGES:
        seconds, calls = 0.0, 0
        for (file, _, function), (_, primitive_calls, _, cumulative, _) in stats.stats.items():
            if function == name and file.endswith(suffix):
                seconds += cumulative
                calls += primitive_calls
        found[label] = (seconds, calls)
    return found


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--preset", default="minigrid-doorkey")
    parser.add_argument("--env", default="MiniGrid-DoorKey-6x6-v0")
    parser.add_argument("--updates", type=int, default=60)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=REPO / "benchmarks" / "results" / "update_profile.md")
    args = parser.parse_args()

    algo = build(args.preset, args.env, args.seed)
    try:
        while algo.local_replay_buffer.get_num_timesteps() < 2 * algo.config.num_steps_sampled_before_learning_starts:
            algo.train()
        batches = cut_batches(algo, 2 * args.updates + 10)
        run_updates(algo, batches[:10])  # warm-up: first-call allocations and lazy imports
        wall = time.perf_counter()
        run_updates(algo, batches[10 : 10 + args.updates])
        plain_s = (time.perf_counter() - wall) / args.updates

        profiler = cProfile.Profile()
        profiler.enable()
        run_updates(algo, batches[10 + args.updates :])
        profiler.disable()
        stages = stage_times(pstats.Stats(profiler))

        with torch.profiler.profile(activities=[torch.profiler.ProfilerActivity.CPU]) as ops:
            run_updates(algo, batches[10 : 10 + args.updates // 4])
        op_table = ops.key_averages().table(sort_by="self_cpu_time_total", row_limit=20)
        transitions = algo.config.train_batch_size_per_learner
    finally:
        algo.stop()

    total = stages["learner_group.update (all)"][0]
    lines = [
        "# One SOC update, profiled",
        "",
        f"`python benchmarks/update_profile.py --preset {args.preset} --env {args.env} --updates {args.updates}`",
        (
            f"({platform.processor() or platform.machine()}, {torch.get_num_threads()} torch threads, torch "
            f"{torch.__version__}). One update trains {transitions} transitions (padding included)."
        ),
        "",
        f"Without a profiler: **{plain_s * 1000:.1f} ms per update** (mean of {args.updates}).",
        "",
        (
            f"Under cProfile ({args.updates} updates; inclusive CPU time, so nested stages overlap; cProfile's "
            "own cost inflates calls-heavy stages):"
        ),
        "",
        "| stage | ms per update | share of update | calls per update |",
        "|---|---|---|---|",
    ]
    for label, (seconds, calls) in stages.items():
        share = seconds / total if total else float("nan")
        lines.append(f"| {label} | {seconds / args.updates * 1000:.1f} | {share:.0%} | {calls / args.updates:.1f} |")
    lines += [
        "",
        f"torch.profiler, {args.updates // 4} updates, top 20 ops by self CPU time:",
        "",
        "```",
        op_table,
        "```",
    ]
    args.out.write_text("\n".join(lines) + "\n")
    print("\n".join(lines[:-4]))


if __name__ == "__main__":
    main()
