"""Single-core env speed and random-policy success rate of every thesis environment.

The success rate of a uniformly random policy is the floor a learning curve
must clear; it also motivates Sparse Reacher's default tolerance (see
``soc_rllib/envs/sparse_reacher.py``). Writes ``benchmarks/results/envs.md``.

    python benchmarks/env_stats.py [--episodes 500]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from soc_rllib.envs import MOVING_BANDITS, SPARSE_REACHER, THESIS_MINIGRID, make_env

CASES = [
    *[(name, {}) for name in THESIS_MINIGRID],
    *[(MOVING_BANDITS, {"num_goals": m}) for m in (2, 5, 25)],
    (SPARSE_REACHER, {"tolerance": 0.03}),
    (SPARSE_REACHER, {"tolerance": 0.003}),
]


def random_policy_stats(name: str, env_config: dict, episodes: int, seed: int = 0) -> dict:
    env = make_env(name, env_config)
    env.action_space.seed(seed)
    steps, successes, returns = 0, 0, []
    start = time.perf_counter()
    for episode in range(episodes):
        env.reset(seed=seed + episode)
        done, episode_return = False, 0.0
        while not done:
            _, reward, terminated, truncated, _ = env.step(env.action_space.sample())
            steps += 1
            episode_return += reward
            done = terminated or truncated
        successes += terminated
        returns.append(episode_return)
    elapsed = time.perf_counter() - start
    return {
        "steps_per_s": steps / elapsed,
        "success_rate": successes / episodes,
        "mean_return": float(np.mean(returns)),
        "mean_length": steps / episodes,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=500)
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "results" / "envs.md")
    args = parser.parse_args()

    rows = [
        "| env | env_config | steps/s (1 core) | random success rate | random mean return | mean length |",
        "|---|---|---|---|---|---|",
    ]
    for name, env_config in CASES:
        s = random_policy_stats(name, env_config, args.episodes)
        rows.append(
            f"| {name} | `{env_config}` | {s['steps_per_s']:,.0f} | {s['success_rate']:.3f} | "
            f"{s['mean_return']:.3f} | {s['mean_length']:.1f} |"
        )
        print(rows[-1], flush=True)
    header = f"# Environment statistics\n\nUniformly random policy, {args.episodes} episodes per row, seeds 0..{args.episodes - 1}, one process.\n\n"
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(header + "\n".join(rows) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
