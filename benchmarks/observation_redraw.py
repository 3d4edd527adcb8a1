"""What a trained Moving Bandits policy acts on: its return when parts of every observation are redrawn.

Gradient saliency (``soc-rllib analyze``) says how sensitive log pi is to each feature, not whether the
action depends on it. This is the causal check: the checkpoint's policy acts as in training (sampled),
and at every step the named parts of its observation (the env's ``observation_groups``: ``true_goal``,
``other_goals``, ``noise``, ...) are replaced by those of a fresh episode of the same env, so they keep
their distribution but carry nothing about this episode. The env itself is untouched: the reward still
comes from the true goal. A policy that ignores the distractors keeps its return when ``other_goals``
and ``noise`` are redrawn; one that reads the true goal falls to the blind rate when ``true_goal`` is.

    python benchmarks/observation_redraw.py --env-config '{num_goals: 25, variant: authors}' \\
        --episodes 100 --out benchmarks/results/moving_bandits_study/redraw_authors25.md \\
        "SOC seed 0=results/reproduction_mb_authors_25goals/SOC_.../checkpoint_000014" ...
"""

from __future__ import annotations

import argparse
from pathlib import Path

import gymnasium as gym
import numpy as np
import yaml

from soc_rllib.analysis.checkpoint import check_spaces, inspect_checkpoint, load_module
from soc_rllib.analysis.rollout import run_episodes
from soc_rllib.envs import make_env

CONDITIONS = {
    "nothing redrawn": (),
    "other goals and noise redrawn": ("other_goals", "noise"),
    "true goal redrawn": ("true_goal",),
}
"""Each condition's parts of the observation taken from a fresh episode at every step."""


class RedrawnParts(gym.ObservationWrapper):
    """Every observation with ``parts`` replaced by the same parts of a fresh episode of ``donor``."""

    def __init__(self, env: gym.Env, donor: gym.Env, parts: tuple[str, ...], seed: int) -> None:
        super().__init__(env)
        self.donor, self.parts, self.next_seed = donor, parts, seed

    def observation(self, observation: np.ndarray) -> np.ndarray:
        if not self.parts:
            return observation
        fresh, _ = self.donor.reset(seed=self.next_seed)
        self.next_seed += 1
        mine = self.env.unwrapped.observation_groups(observation)
        theirs = self.donor.unwrapped.observation_groups(fresh)
        redrawn = observation.copy()
        for part in self.parts:
            redrawn[mine[part]] = fresh[theirs[part]]
        return redrawn


def returns_under(checkpoint: str, env: str, env_config: dict, episodes: int, seed: int) -> dict[str, tuple]:
    """Per condition: (mean return, std over episodes, mean episode length)."""
    info = inspect_checkpoint(checkpoint)
    module = load_module(info)
    results = {}
    for condition, parts in CONDITIONS.items():
        environment = RedrawnParts(make_env(env, env_config), make_env(env, env_config), parts, seed=10**6 + seed)
        try:
            check_spaces(info, environment, env)
            if not hasattr(environment.unwrapped, "observation_groups"):
                raise SystemExit(f"{env} names no parts of its observation (observation_groups)")
            rollout = run_episodes(module, environment, episodes, seed=seed, explore=True, num_frames=0)
        finally:
            environment.close()
        returns = np.asarray(rollout.episode_return)
        results[condition] = (returns.mean(), returns.std(ddof=1), rollout.num_steps / episodes)
    return results


def table(rows: dict[str, dict[str, tuple]]) -> str:
    lines = [
        "| checkpoint | " + " | ".join(CONDITIONS) + " |",
        "|---|" + "---|" * len(CONDITIONS),
    ]
    for label, results in rows.items():
        cells = [f"{mean:.2f} ± {std:.2f} ({length:.1f} steps)" for mean, std, length in results.values()]
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("checkpoints", nargs="+", help="LABEL=CHECKPOINT_DIR")
    parser.add_argument("--env", default="MovingBandits-v0")
    parser.add_argument("--env-config", default="{}", help="the env's env_config as a YAML mapping")
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--seed", type=int, default=0, help="env seed of the first episode")
    parser.add_argument("--out", type=Path, help="also write the table (with the command) here")
    args = parser.parse_args(argv)
    env_config = yaml.safe_load(args.env_config) or {}
    rows = {}
    for item in args.checkpoints:
        label, _, checkpoint = item.rpartition("=")  # labels may hold "=" (top_k=4), paths do not
        if not checkpoint:
            raise SystemExit(f"{item!r}: expected LABEL=CHECKPOINT_DIR")
        rows[label] = returns_under(checkpoint, args.env, env_config, args.episodes, args.seed)
        print(label, {c: round(r[0], 2) for c, r in rows[label].items()}, flush=True)
    text = (
        f"{args.env} {env_config}, {args.episodes} episodes per cell (env seeds {args.seed}-"
        f"{args.seed + args.episodes - 1}), sampled actions, options and terminations; mean ± std of the "
        "return over episodes and the mean episode length.\n\n" + table(rows) + "\n"
    )
    print(text)
    if args.out:
        args.out.write_text(f"# Observation redraw (`benchmarks/observation_redraw.py`)\n\n{text}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
