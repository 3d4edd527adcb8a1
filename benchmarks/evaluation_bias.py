"""How far RLlib's "first episodes to end" evaluation is from the policy's return, on trained checkpoints.

For each Algorithm checkpoint (any algorithm the experiment runner trains), on the
same restored weights and the same 8-env evaluation EnvRunner:

* ``first to end``: RLlib's ``sample(num_episodes=N)``, what ``algo.evaluate()`` does
  without a custom evaluation function (the project's protocol before the fix);
* ``counted``: ``soc_rllib.experiments.evaluation``'s quotas (each env's first
  episodes count), the protocol of ``soc-rllib tune`` now;
* ``reference``: the counted protocol with ``--reference-episodes`` episodes, an
  unbiased estimate of the policy's mean return with a small standard error.

Writes a Markdown table and a JSON file::

    python benchmarks/evaluation_bias.py CHECKPOINT [CHECKPOINT ...] --repeats 5 \\
        --out benchmarks/results/evaluation_bias_table.md --json benchmarks/results/evaluation_bias.json
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import ray
import torch
from ray.rllib.algorithms.algorithm import Algorithm
from ray.rllib.utils.metrics import EPISODE_RETURN_MEAN, NUM_ENV_STEPS_SAMPLED

import soc_rllib  # noqa: F401  (registers the env names)
from soc_rllib.experiments.evaluation import counted_episode_metrics, record_episode_end


def restore_for_evaluation(checkpoint: Path, explore: bool) -> Algorithm:
    """The checkpoint's algorithm, rebuilt with the counting callback on its evaluation EnvRunner."""
    trained = Algorithm.from_checkpoint(str(checkpoint.resolve()))
    config = trained.config.copy(copy_frozen=False)
    trained.stop()
    # 8 envs, as the committed table measured (the experiments now evaluate on one env per episode).
    config.evaluation(
        evaluation_config={
            "explore": explore,
            "callbacks_on_episode_end": record_episode_end,
            "num_envs_per_env_runner": 8,
        }
    )
    algo = config.build_algo()
    algo.restore_from_path(str(checkpoint.resolve()))
    # evaluate() syncs the learner's weights to the evaluation EnvRunner first; sampling on it directly must too.
    algo.eval_env_runner_group.sync_weights(from_worker_or_learner_group=algo.learner_group, inference_only=True)
    return algo


def first_to_end(env_runner, episodes: int) -> tuple[float, int]:
    """RLlib's episode-unit sampling: the mean return of the first ``episodes`` to end, and its env steps."""
    done = env_runner.sample(num_episodes=episodes)
    results = env_runner.get_metrics()  # also clears the runner's episode lists, as evaluate() would
    return float(np.mean([episode.get_return() for episode in done])), int(results[NUM_ENV_STEPS_SAMPLED].peek())


def counted(env_runner, episodes: int) -> tuple[float, int]:
    results = counted_episode_metrics(env_runner, episodes)
    return float(results[EPISODE_RETURN_MEAN].peek()), int(results[NUM_ENV_STEPS_SAMPLED].peek())


def timed(protocol, env_runner, episodes: int) -> dict[str, float]:
    started = time.perf_counter()
    mean_return, env_steps = protocol(env_runner, episodes)
    return {"return": mean_return, "env_steps": env_steps, "seconds": time.perf_counter() - started}


def measure(checkpoint: Path, episodes: int, repeats: int, reference_episodes: int, explore: bool) -> dict:
    algo = restore_for_evaluation(checkpoint, explore)
    env_runner = algo.eval_env_runner
    # One protocol after the other, each as a trial runs it: RLlib re-seeds the envs at every episode-unit
    # evaluation (so each of them meets the same layouts), while counted evaluations after the first go on
    # with fresh ones.
    runs = {
        "first_to_end": [timed(first_to_end, env_runner, episodes) for _ in range(repeats)],
        "counted": [timed(counted, env_runner, episodes) for _ in range(repeats)],
    }
    reference = timed(counted, env_runner, reference_episodes)
    num_envs = env_runner.num_envs
    algo.stop()
    return {"checkpoint": str(checkpoint), "num_envs": num_envs, "reference": reference, **runs}


def summary(values: list[float]) -> str:
    return f"{np.mean(values):.3f} ± {np.std(values, ddof=1):.3f}" if len(values) > 1 else f"{values[0]:.3f}"


def table(results: list[dict], episodes: int, reference_episodes: int) -> list[str]:
    lines = [
        (
            f"| checkpoint | reference ({reference_episodes} counted episodes) | first {episodes} to end | "
            f"counted, {episodes} episodes | seconds per evaluation (first to end / counted) | "
            "env steps per evaluation (first to end / counted) |"
        ),
        "|---|---|---|---|---|---|",
    ]
    for result in results:
        first, mine = result["first_to_end"], result["counted"]
        lines.append(
            f"| {result['checkpoint']} | {result['reference']['return']:.3f} "
            f"| {summary([run['return'] for run in first])} | {summary([run['return'] for run in mine])} "
            f"| {np.mean([run['seconds'] for run in first]):.1f} / {np.mean([run['seconds'] for run in mine]):.1f} "
            f"| {np.mean([run['env_steps'] for run in first]):,.0f} / {np.mean([run['env_steps'] for run in mine]):,.0f} |"
        )
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("checkpoints", nargs="+", type=Path)
    parser.add_argument("--episodes", type=int, default=20, help="episodes per evaluation (the experiments' 20)")
    parser.add_argument("--repeats", type=int, default=5, help="evaluations per protocol and checkpoint")
    parser.add_argument("--reference-episodes", type=int, default=160)
    parser.add_argument("--greedy", action="store_true", help="evaluate greedily (default: sampled, as in training)")
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "results" / "evaluation_bias_table.md")
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args()
    torch.set_num_threads(1)  # one core, as a trial's EnvRunner has: the numbers are a trial's evaluation
    ray.init(num_cpus=1, include_dashboard=False, log_to_driver=False)
    results = [
        measure(checkpoint, args.episodes, args.repeats, args.reference_episodes, not args.greedy)
        for checkpoint in args.checkpoints
    ]
    lines = [
        "# First episodes to end against counted episodes: the evaluation's bias",
        "",
        (
            f"{args.repeats} evaluations of {args.episodes} episodes per protocol and checkpoint, one protocol after the other, "
            f"{'greedy' if args.greedy else 'sampled as in training'}, on the checkpoint's evaluation EnvRunner "
            f"({results[0]['num_envs']} envs); mean ± std over the evaluations."
        ),
        "",
        *table(results, args.episodes, args.reference_episodes),
    ]
    args.out.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    if args.json:
        args.json.write_text(json.dumps(results, indent=1) + "\n")


if __name__ == "__main__":
    main()
