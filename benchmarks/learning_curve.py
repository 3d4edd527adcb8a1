"""Single-seed learning curve of an algorithm on a preset: when does evaluation reach a target?

Evaluates after every training iteration and writes the curve as CSV plus a
Markdown summary (env steps at which the evaluation return first reaches
``--target``, and the final V) to ``benchmarks/results/``, updated after every
iteration so that an interrupted run keeps both.

    python benchmarks/learning_curve.py --algo soc --preset minigrid-empty --budget 200000
"""

from __future__ import annotations

import argparse
import csv
import time
from pathlib import Path

import ray

from soc_rllib import OCConfig, SOCConfig
from soc_rllib.algorithms.threads import set_learner_threads

ALGORITHMS = {"soc": SOCConfig, "oc": OCConfig}


def summarize(curve_path: Path, target: float, title: str) -> str:
    """Markdown summary of a (possibly interrupted) curve: first step at ``target`` and final V."""
    with curve_path.open() as handle:
        rows = [(int(r["env_steps"]), float(r["eval_return"]), float(r["seconds"])) for r in csv.DictReader(handle)]
    first_hit = next((steps for steps, value, _ in rows if value >= target), None)
    steps, final, seconds = rows[-1]
    summary = (
        f"# {title}\n\n"
        f"- trained: {steps} env steps in {seconds:.0f} s ({len(rows)} evaluations)\n"
        f"- first evaluation return >= {target}: {f'at {first_hit} env steps' if first_hit else 'not reached'}\n"
        f"- final V (mean evaluation return): {final:.3f}\n"
        f"- curve: {curve_path.name}\n"
    )
    curve_path.with_suffix(".md").write_text(summary)
    return summary


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--algo", choices=sorted(ALGORITHMS), default="soc")
    parser.add_argument("--preset", default="minigrid-empty")
    parser.add_argument("--budget", type=int, default=200_000, help="env steps")
    parser.add_argument("--target", type=float, default=0.9)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--eval-episodes", type=int, default=20)
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "results")
    args = parser.parse_args()

    name = f"{args.algo}_{args.preset}_seed{args.seed}"
    title = f"{args.algo.upper()} on preset {args.preset}, seed {args.seed}, {args.eval_episodes} evaluation episodes"
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    config = (
        ALGORITHMS[args.algo]
        .from_preset(args.preset)
        .evaluation(evaluation_interval=1, evaluation_duration=args.eval_episodes, evaluation_duration_unit="episodes")
        .debugging(seed=args.seed)
    )
    set_learner_threads(config)  # as the Tune runner does in each trial's process
    algo = config.build_algo()
    args.out.mkdir(parents=True, exist_ok=True)
    curve_path = args.out / f"{name}.csv"
    start = time.perf_counter()
    with curve_path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["env_steps", "eval_return", "train_return", "seconds"])
        steps = 0
        while steps < args.budget:
            result = algo.train()
            steps = int(result["env_runners"]["num_env_steps_sampled_lifetime"])
            evaluation = result["evaluation"]["env_runners"]["episode_return_mean"]
            seconds = time.perf_counter() - start
            writer.writerow([steps, evaluation, result["env_runners"].get("episode_return_mean"), round(seconds, 1)])
            handle.flush()
            print(f"{steps:>8} steps  eval {evaluation:.3f}  {seconds:.0f}s", flush=True)
            summarize(curve_path, args.target, title)  # an interrupted run keeps its summary
    algo.stop()
    print(summarize(curve_path, args.target, title))


if __name__ == "__main__":
    main()
