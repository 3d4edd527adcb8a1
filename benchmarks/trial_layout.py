"""Which layout finishes a grid of trials sooner on this machine: two 1-CPU trials at once, or one with a remote EnvRunner.

Layout ``two_local``: every trial samples in its own process (``num_env_runners: 0``), two trials at once.
Layout ``one_remote``: each algorithm's own EnvRunner (one remote EnvRunner, so a trial holds both
CPUs), one trial at a time. Both run the same cut-down copy of an experiment file (its rows, seeds,
budget and evaluation; by default ``tune_configs/reproduction/reproduction_doorkey.yaml``'s SOC and PPO-LSTM rows,
2 seeds, 30k env steps, an evaluation of 20 episodes every 10k), each layout's whole grid timed from
``run_experiment``'s call to its return inside one Ray instance, the layouts run in turn ``--repeats`` times
(this machine's speed drifts between runs). Writes ``benchmarks/results/trial_layout.md``:

    python benchmarks/trial_layout.py
    python benchmarks/trial_layout.py --rows SOC --seeds 1 --budget 2000 --eval-interval 1000 --repeats 1 --out /tmp/t
"""

from __future__ import annotations

import argparse
import platform
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
import ray
import yaml

from soc_rllib.experiments import result_keys as keys
from soc_rllib.experiments import run_experiment
from soc_rllib.experiments.report import load_experiment

REPO = Path(__file__).resolve().parents[1]
SPEC = REPO / "tune_configs" / "reproduction" / "reproduction_doorkey.yaml"
LAYOUTS = {
    "two_local": {"num_env_runners": 0, "max_concurrent_trials": 2},
    "one_remote": {"max_concurrent_trials": 1},
}
"""Each layout's ``resources``; ``one_remote`` keeps every algorithm's own EnvRunners."""


def layout_document(document: dict[str, Any], layout: str, rows: list[str], seeds: int, budget: int, interval: int):
    """``document`` cut down to ``rows`` and ``seeds``, with the measurement's budget and the layout's resources."""
    algorithms = [
        entry
        for entry in document["algorithms"]
        if (entry if isinstance(entry, str) else entry.get("label", entry["name"])) in rows
    ]
    if len(algorithms) != len(rows):
        raise SystemExit(f"--rows {','.join(rows)}: not all of them are rows of {SPEC}")
    evaluation = {**document.get("evaluation", {}), "interval_env_steps": interval}
    return {
        **{key: value for key, value in document.items() if key != "resources"},
        "name": f"layout_{layout}",
        "algorithms": algorithms,
        "seeds": list(range(seeds)),
        "budget_env_steps": budget,
        "evaluation": evaluation,
        "resources": LAYOUTS[layout],
        "checkpoint": {"every_evaluations": 1000, "num_to_keep": 1, "replay_buffer": False},
    }


def measure(document: dict[str, Any], workdir: Path, repeat: int) -> dict[str, Any]:
    """Runs one layout's grid; its wall-clock seconds, env steps and each trial's own env steps/s."""
    path = workdir / f"{document['name']}_{repeat}.yaml"
    path.write_text(yaml.safe_dump(document))
    start = time.perf_counter()
    summary = run_experiment(path, storage=workdir / f"storage_{repeat}", verbose=0)
    seconds = time.perf_counter() - start
    if summary.num_errors:
        raise SystemExit(f"{document['name']}: {summary.num_errors} trial(s) failed; see {summary.experiment_dir}")
    runs = load_experiment(summary.experiment_dir).runs
    env_steps = sum(run.last_env_steps for run in runs)
    per_trial = [run.last_env_steps / run.last(keys.WALL_CLOCK_S) for run in runs]
    return {"seconds": seconds, "env_steps": env_steps, "per_trial_env_steps_per_s": per_trial}


def markdown(runs: dict[str, list[dict[str, Any]]], rows: list[str], seeds: int, budget: int, interval: int) -> str:
    episodes = yaml.safe_load(SPEC.read_text())["evaluation"]["episodes"]
    lines = [
        "# Trial layout: two 1-CPU trials at once, or one trial with a remote EnvRunner",
        "",
        (
            f"`python benchmarks/trial_layout.py` on {platform.node()} ({platform.processor() or platform.machine()}, "
            f"2 CPUs for Ray), {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}. The grid: "
            f"`{SPEC.relative_to(REPO)}`'s rows {', '.join(rows)} x {seeds} seeds, {budget:,} env steps each, "
            f"{episodes} sampled evaluation episodes every {interval:,} env steps, one checkpoint at the end. "
            "Seconds: the whole grid, from the runner's call to its return (trials' start-up, evaluation and "
            "checkpoints included; Ray started once before). The layouts ran in turn."
        ),
        "",
        "| layout | resources | grid seconds (each repeat) | grid env steps/s (mean ± std) | one trial's env steps/s |",
        "|---|---|---|---|---|",
    ]
    for layout, measured in runs.items():
        rates = [run["env_steps"] / run["seconds"] for run in measured]
        per_trial = [rate for run in measured for rate in run["per_trial_env_steps_per_s"]]
        spread = f" ± {np.std(rates, ddof=1):.0f}" if len(rates) > 1 else ""
        seconds = ", ".join(f"{run['seconds']:.0f}" for run in measured)
        lines.append(
            f"| {layout} | `{LAYOUTS[layout]}` | {seconds} "
            f"| {np.mean(rates):.0f}{spread} | {np.mean(per_trial):.0f} (range {min(per_trial):.0f}-{max(per_trial):.0f}) |"
        )
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rows", default="SOC,PPO-LSTM", help="comma-separated algorithm labels of the file")
    parser.add_argument("--seeds", type=int, default=2)
    parser.add_argument("--budget", type=int, default=30_000, help="env steps per trial")
    parser.add_argument("--eval-interval", type=int, default=10_000)
    parser.add_argument("--repeats", type=int, default=1, help="times each layout is run, in turn")
    parser.add_argument("--out", type=Path, default=REPO / "benchmarks" / "results")
    args = parser.parse_args(argv)
    rows = args.rows.split(",")
    document = yaml.safe_load(SPEC.read_text())
    ray.init(num_cpus=2, log_to_driver=False)
    runs: dict[str, list[dict[str, Any]]] = {layout: [] for layout in LAYOUTS}
    with tempfile.TemporaryDirectory() as workdir:
        for repeat in range(args.repeats):
            for layout in LAYOUTS:
                doc = layout_document(document, layout, rows, args.seeds, args.budget, args.eval_interval)
                runs[layout].append(measure(doc, Path(workdir), repeat))
                print(layout, repeat, runs[layout][-1], flush=True)
    text = markdown(runs, rows, args.seeds, args.budget, args.eval_interval)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "trial_layout.md").write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
