"""Single-core env speed and random-policy success rate of every thesis environment.

The success rate of a uniformly random policy is the floor a learning curve
must clear; it also motivates Sparse Reacher's default tolerance (see
``soc_rllib/envs/sparse_reacher.py``). For Moving Bandits two scripted policies
bracket what learning can mean there: one that visits the goals nearest-first
and ignores which one pays (the most a policy blind to the goal's identity can
reach), and one that walks straight to the true goal. Writes
``benchmarks/results/envs.md``.

    python benchmarks/env_stats.py [--episodes 500]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from soc_rllib.envs import MOVING_BANDITS, SPARSE_REACHER, THESIS_MINIGRID, make_env
from soc_rllib.envs.moving_bandits import VARIANTS

CASES = [
    *[(name, {}) for name in THESIS_MINIGRID],
    *[(MOVING_BANDITS, {"num_goals": m, "variant": v}) for v in VARIANTS for m in (2, 5, 25)],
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


_TOWARDS_X = {True: 1, False: 2}  # +x, -x in MovingBanditsEnv's actions
_TOWARDS_Y = {True: 3, False: 4}  # +y, -y


def _step_towards(agent: np.ndarray, target: np.ndarray) -> int:
    """The action that closes the larger of the two axis gaps to ``target``."""
    gap = target - agent
    return _TOWARDS_X[gap[0] > 0] if abs(gap[0]) >= abs(gap[1]) else _TOWARDS_Y[gap[1] > 0]


def _true_goal(observation: np.ndarray, num_goals: int, variant: str) -> int:
    """The true goal as the observation gives it: the one-hot ("redrawn") or the scalar index ("authors")."""
    marker = observation[2 + 2 * num_goals :]
    return int(np.argmax(marker)) if variant == "redrawn" else round(float(marker[0]))


def scripted_moving_bandits_return(
    num_goals: int, read_identity: bool, episodes: int, seed: int = 0, variant: str = "redrawn"
) -> float:
    """Mean return of a scripted policy that reads only the observation (agent, goals, the true goal's mark).

    ``read_identity``: walk to the goal the observation marks; otherwise visit the goals nearest-first.
    """
    env = make_env(MOVING_BANDITS, {"num_goals": num_goals, "variant": variant})
    returns = []
    for episode in range(episodes):
        observation, _ = env.reset(seed=seed + episode)
        goals = observation[2 : 2 + 2 * num_goals].reshape(num_goals, 2)
        unvisited = list(range(num_goals))
        target = _true_goal(observation, num_goals, variant) if read_identity else None
        done, episode_return = False, 0.0
        while not done:
            agent = observation[:2]
            reached = target is not None and np.linalg.norm(agent - goals[target]) <= env.unwrapped.goal_radius
            if not read_identity and (target is None or reached):
                target = min(unvisited, key=lambda goal: np.linalg.norm(agent - goals[goal]))
                unvisited.remove(target)
            observation, reward, terminated, truncated, _ = env.step(_step_towards(agent, goals[target]))
            episode_return += reward
            done = terminated or truncated
        returns.append(episode_return)
    return float(np.mean(returns))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=500)
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "results" / "envs.md")
    args = parser.parse_args()

    rows = [
        "| env | env_config | steps/s (1 core) | random success rate | random mean return | mean length |",
        "|---|---|---|---|---|---|",
    ]
    random_bandit_returns = {}
    for name, env_config in CASES:
        s = random_policy_stats(name, env_config, args.episodes)
        if name == MOVING_BANDITS:
            random_bandit_returns[env_config["variant"], env_config["num_goals"]] = s["mean_return"]
        rows.append(
            f"| {name} | `{env_config}` | {s['steps_per_s']:,.0f} | {s['success_rate']:.3f} | "
            f"{s['mean_return']:.3f} | {s['mean_length']:.1f} |"
        )
        print(rows[-1], flush=True)
    rows += [
        "",
        "## Moving Bandits: scripted policies",
        "",
        "Mean return (= success rate) of a policy that visits the goals nearest-first, blind to which one pays,",
        "and of one that walks straight to the goal the observation marks; same episodes as above.",
        "",
        "| variant | num_goals | uniformly random | goals nearest-first, identity ignored | straight to the true goal |",
        "|---|---|---|---|---|",
    ]
    for (variant, num_goals), random_return in random_bandit_returns.items():
        blind, oracle = (
            scripted_moving_bandits_return(num_goals, read_identity, args.episodes, variant=variant)
            for read_identity in (False, True)
        )
        rows.append(f"| {variant} | {num_goals} | {random_return:.3f} | {blind:.3f} | {oracle:.3f} |")
        print(rows[-1], flush=True)
    header = f"# Environment statistics\n\nUniformly random policy, {args.episodes} episodes per row, seeds 0..{args.episodes - 1}, one process.\n\n"
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(header + "\n".join(rows) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
