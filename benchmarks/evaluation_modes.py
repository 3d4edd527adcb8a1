"""Sampled against greedy evaluation of trained SOC/OC checkpoints: the same episodes, both modes.

Each checkpoint's RLModule acts in this process (``soc_rllib.analysis``'s
rollout, no Ray) for ``--episodes`` episodes per mode, on the same env seeds:
``explore=True`` samples actions, options (epsilon-greedy) and beta as in
training, ``explore=False`` takes the argmax action and option and ends an
option when beta > 0.5. Writes a Markdown table (mean return ± std, success
rate, mean option duration) to ``--out``:

    python benchmarks/evaluation_modes.py CHECKPOINT [CHECKPOINT ...] --env MiniGrid-DoorKey-5x5-v0 \\
        --out benchmarks/results/evaluation_modes.md
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

import soc_rllib  # noqa: F401  (registers the env names)
from soc_rllib.analysis.checkpoint import check_spaces, inspect_checkpoint, load_module
from soc_rllib.analysis.rollout import run_episodes
from soc_rllib.analysis.statistics import option_statistics
from soc_rllib.envs import make_env


def evaluate(checkpoint: Path, env_name: str, episodes: int, explore: bool, seed: int) -> dict[str, float]:
    info = inspect_checkpoint(checkpoint)
    env = make_env(env_name)
    check_spaces(info, env, env_name)
    rollout = run_episodes(load_module(info), env, episodes, seed=seed, explore=explore, num_frames=0)
    returns = np.asarray(rollout.episode_return)
    stats = option_statistics(rollout, info.model_config["num_options"])
    return {
        "mean": float(returns.mean()),
        "std": float(returns.std(ddof=1)) if returns.size > 1 else float("nan"),
        "success": float(np.mean(rollout.episode_terminated)),
        "duration": float(stats["mean_duration_steps"]),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("checkpoints", nargs="+", type=Path)
    parser.add_argument("--env", required=True)
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--seed", type=int, default=10_000, help="env seed of the first episode (both modes)")
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "results" / "evaluation_modes.md")
    args = parser.parse_args()
    lines = [
        f"# Sampled vs greedy evaluation on {args.env}",
        "",
        f"{args.episodes} episodes per checkpoint and mode, env seeds {args.seed}.. (the same in both modes).",
        "",
        "| checkpoint | mode | return (mean ± std) | success rate | mean option duration |",
        "|---|---|---|---|---|",
    ]
    for checkpoint in args.checkpoints:
        for explore in (True, False):
            r = evaluate(checkpoint, args.env, args.episodes, explore, args.seed)
            mode = "sampled (explore=True)" if explore else "greedy (explore=False)"
            row = f"| `{checkpoint}` | {mode} | {r['mean']:.3f} ± {r['std']:.3f} | {r['success']:.2f} | {r['duration']:.1f} |"
            lines.append(row)
            print(row, flush=True)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text("\n".join(lines) + "\n")
    print(args.out)


if __name__ == "__main__":
    main()
