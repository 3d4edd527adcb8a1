"""Time to solve MiniGrid-DoorKey-6x6: env steps and wall-clock until the evaluation return first reaches 0.8.

Rows: SOC and OC with their defaults (preset ``minigrid-doorkey``) and PPO-LSTM
with rl-starter-files' MiniGrid settings (``PPO-MiniGrid``), seeds 0, 1, 2. Every
(row, seed) is an experiment of the project's Tune runner of its own, with the
protocol of ``tune_configs/studies/time_to_solve.yaml`` (20 evaluation episodes every
10,000 env steps, actions sampled as in training), ending at its first evaluation
at the target (``--target``) or else at its row's budget; they run
one after another, seed by seed, on this machine. Each finished run goes to
``time_to_solve.json`` as it finishes and the table to ``time_to_solve.md``
(both in ``--out``); ``--resume`` keeps the finished runs and restarts an
interrupted one from scratch, so that its seconds start from zero.

    python benchmarks/time_to_solve.py              # every row and seed: hours
    python benchmarks/time_to_solve.py --resume     # after an interruption
    python benchmarks/time_to_solve.py --rows-from tune_configs/studies/levers_doorkey.yaml --rows "SOC preset,SOC replay 64" \\
        --seeds 0,1,2,3,4 --out benchmarks/results/time_to_solve_levers   # another file's rows, this protocol
    python benchmarks/time_to_solve.py --rows SOC,PPO-MiniGrid --seeds 0 --budget-scale 0.01 \\
        --env MiniGrid-Empty-5x5-v0 --eval-interval 1000 --eval-episodes 5 --out /tmp/tts   # a smoke run
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import ray
import torch
import yaml

from soc_rllib.algorithms.ppo_lstm.ppo_lstm import MINIGRID_PPO_TRAINING
from soc_rllib.experiments import load_spec, run_experiment
from soc_rllib.experiments import result_keys as keys
from soc_rllib.experiments.metrics import first_at_or_above
from soc_rllib.experiments.report import format_mean_std, load_experiment
from soc_rllib.experiments.storage import safe_label
from soc_rllib.experiments.trial_config import build_algorithm_config

REPO = Path(__file__).resolve().parents[1]
SPEC = REPO / "tune_configs" / "studies" / "time_to_solve.yaml"
RESULTS_JSON = "time_to_solve.json"
RESULTS_MD = "time_to_solve.md"
ALGORITHM_BUDGETS = {"SOC": 500_000, "OC": 500_000, "PPO-MiniGrid": 300_000}
"""Env steps per run of a row of each algorithm (its ``name`` in the file): PPO reached 0.9 at 74k in the design's run."""
ENV_RUNNER_SETTINGS = ("num_env_runners", "num_envs_per_env_runner")
SOC_SETTINGS = ("lr", "gamma", "alpha", "num_options", "td_lambda", "tau", "replay_ratio")
SHOWN_SETTINGS = {
    "SOC": (*SOC_SETTINGS, "num_mechanisms", "top_k", "state_abstraction"),
    "OC": (*SOC_SETTINGS, "state_abstraction"),
    "PPO-MiniGrid": tuple(MINIGRID_PPO_TRAINING),
}
"""The settings the table names for each algorithm's rows, read from the config a run trains."""


def entry_name_and_label(entry: str | dict[str, Any]) -> tuple[str, str]:
    """An ``algorithms`` entry's algorithm name and row label (a bare name is its own label)."""
    if isinstance(entry, str):
        return entry, entry
    return entry["name"], entry.get("label", entry["name"])


def file_rows(document: dict[str, Any]) -> dict[str, str]:
    """``{row label: algorithm name}`` of an experiment file, in its order."""
    rows = {label: name for name, label in map(entry_name_and_label, document["algorithms"])}
    unknown = sorted({name for name in rows.values() if name not in ALGORITHM_BUDGETS})
    if unknown:
        raise ValueError(f"no budget for {unknown}; rows of {', '.join(ALGORITHM_BUDGETS)} only")
    return rows


def run_document(
    document: dict[str, Any],
    row: str,
    seed: int,
    budget: int,
    *,
    env: str | None = None,
    eval_interval: int | None = None,
    eval_episodes: int | None = None,
    target: float | None = None,
) -> dict[str, Any]:
    """The experiment file of one run: ``document`` cut down to ``row`` and ``seed``, with the run's budget.

    ``target`` replaces the file's ``evaluation.stop_at_return``: the run ends at its first evaluation there.
    """
    (algorithm,) = [entry for entry in document["algorithms"] if entry_name_and_label(entry)[1] == row]
    (environment,) = document["environments"]
    if env is not None:
        environment = {**environment, "name": env, "label": env}
    evaluation = dict(document.get("evaluation", {}))
    if eval_interval is not None:
        evaluation["interval_env_steps"] = eval_interval
    if eval_episodes is not None:
        evaluation["episodes"] = eval_episodes
    if target is not None:
        evaluation["stop_at_return"] = target
    return {
        **document,
        "name": f"{document['name']}_{safe_label(row)}_seed{seed}",
        "algorithms": [algorithm],
        "environments": [environment],
        "seeds": [seed],
        "budget_env_steps": budget,
        "evaluation": evaluation,
    }


def first_reaching(curve: list[dict[str, float]], target: float) -> dict[str, float] | None:
    """The first evaluation at or above ``target``, with the evaluation seconds up to and including it; else None."""
    index = first_at_or_above([point["eval_return"] for point in curve], target)
    if index is None:
        return None
    point = curve[index]
    evaluation_s = sum(earlier["evaluation_s"] for earlier in curve[: index + 1])
    return {"env_steps": point["env_steps"], "seconds": point["seconds"], "evaluation_s": evaluation_s}


def curve_of(records) -> list[dict[str, float]]:
    """One point per evaluation of a trial's results: env steps, return, trial seconds, that evaluation's seconds."""
    return [
        {
            "env_steps": float(record[keys.ENV_STEPS]),
            "eval_return": float(record[keys.EVAL_RETURN]),
            "seconds": float(record[keys.WALL_CLOCK_S]),
            "evaluation_s": float(record[keys.EVALUATION_S]),
        }
        for record in records
    ]


def ended(curve: list[dict[str, float]], budget: int, target: float) -> bool:
    """Whether a run's curve is that of a run that ended: at its first evaluation at the target, or at its budget."""
    return bool(curve) and (curve[-1]["env_steps"] >= budget or first_reaching(curve, target) is not None)


def row_table(runs: list[dict[str, Any]], seeds: list[int], target: float) -> list[str]:
    """The table of one row: a line per seed (reached, not reached within its budget, or not run), the mean over
    the seeds that reached and the median over every run, a run that did not reach counted at its budget (the
    time-to-solve bar compares medians, so that one slow seed does not decide it)."""
    by_seed = {run["seed"]: run for run in runs}
    lines = [
        (
            f"| seed | env steps to first eval >= {target} | seconds to it (everything included) "
            "| of which evaluation (s) | final eval return | env steps run | run seconds |"
        ),
        "|---|---|---|---|---|---|---|",
    ]
    reached, counted = [], []
    for seed in seeds:
        run = by_seed.get(seed)
        if run is None:
            lines.append(f"| {seed} | not run (`--resume` runs it) | | | | | |")
            continue
        hit = first_reaching(run["curve"], target)
        last = run["curve"][-1]
        ran = f"{last['eval_return']:.2f} | {last['env_steps']:,.0f} | {last['seconds']:.0f}"
        counted.append(hit or {"env_steps": run["budget_env_steps"], "seconds": last["seconds"]})
        if hit is None:
            lines.append(f"| {seed} | not reached within {run['budget_env_steps']:,} | — | — | {ran} |")
        else:
            reached.append(hit)
            lines.append(
                f"| {seed} | {hit['env_steps']:,.0f} | {hit['seconds']:.0f} | {hit['evaluation_s']:.0f} | {ran} |"
            )
    if reached:
        steps = format_mean_std([hit["env_steps"] for hit in reached], ",.0f")
        seconds = format_mean_std([hit["seconds"] for hit in reached], ".0f")
        evaluation = format_mean_std([hit["evaluation_s"] for hit in reached], ".0f")
        lines.append(
            f"| mean ± std ({len(reached)} of {len(seeds)} reached) | {steps} | {seconds} | {evaluation} | | | |"
        )
    else:
        lines.append(f"| mean ± std | none of {len(seeds)} reached | | | | | |")
    if counted:
        unreached = len(counted) - len(reached)
        label = f"median of {len(counted)} run{'s' * (len(counted) > 1)}" + (
            f" ({unreached} not reached, counted at the budget and its run seconds)" if unreached else ""
        )
        steps, seconds = (statistics.median(hit[name] for hit in counted) for name in ("env_steps", "seconds"))
        lines.append(f"| {label} | {steps:,.0f} | {seconds:.0f} | | | | |")
    return lines


def markdown(results: dict[str, Any], rows: list[str], seeds: list[int]) -> str:
    """``time_to_solve.md``: the protocol, the machine, then the settings and the table of each row.

    The rows and seeds are those asked for and those of earlier runs, so that a resume with fewer keeps them.
    """
    protocol = results["protocol"]
    runs = results["runs"]
    rows = [*rows, *dict.fromkeys(run["row"] for run in runs if run["row"] not in rows)]
    seeds = sorted({*seeds, *(run["seed"] for run in runs)})
    target = protocol["target"]
    machines = sorted({json.dumps(run["machine"], sort_keys=True) for run in runs})
    lines = [
        f"# Time to solve {protocol['env']}: first evaluation return >= {target}",
        "",
        (
            f"Protocol (`{protocol['spec']}`"
            + (f", with the rows of `{protocol['rows_from']}`" if protocol.get("rows_from") else "")
            + ", run by `benchmarks/time_to_solve.py`): every (row, seed) is a Tune "
            "experiment of its own, run one after another on one machine; each evaluates "
            f"{protocol['eval_episodes']} episodes every {protocol['eval_interval_env_steps']:,} env steps, "
            f"{'actions (and options, terminations) sampled as in training' if protocol['eval_explore'] else 'greedy'}"
            + (
                ", each env's first episodes counted"
                if protocol.get("eval_counted")
                else ", the first episodes to end counted (the evaluation of before ed52a7a, biased towards short "
                "episodes near the target: `evaluation_bias.md`)"
            )
            + ", until its first evaluation at the target (`evaluation.stop_at_return`) or else the row's budget"
            + (f" (here the script's times {protocol['budget_scale']:g})." if protocol["budget_scale"] != 1 else ".")
        ),
        "",
        (
            "Env steps are those of the first evaluation at or above the target (so they are known to one "
            "evaluation interval; PPO's reports fall on its 2,048-step iterations). Seconds are Tune's "
            "`time_total_s` of the trial at that evaluation: from the trial's start, building the algorithm and "
            "its EnvRunner included, through training and every evaluation up to that one; 'of which evaluation' "
            "is the sum of those evaluations' `timers/evaluation_s`. The one checkpoint, at a run's end, is in "
            "'run seconds' (and in 'seconds to it' when the last evaluation is the first to reach the target). "
            "Ray's and Tune's start before the trial is in none of them; each run's whole call is listed below "
            "the machine. The mean ± sample std is over the seeds that reached the target; the median is over every "
            "run, one that did not reach counted at its budget and its run seconds (a lower bound). A run that reaches "
            "the target stops there, so its 'final eval return' is that evaluation's."
        ),
        "",
        "Machine: "
        + "; ".join(
            "{processor}, {cpus} cores, torch {torch}, Ray {ray}, Python {python}".format(**json.loads(machine))
            for machine in machines
        )
        + ".",
        "",
        "Each run's load average (1 min) at its start, and the seconds of its whole `run_experiment` call "
        "(Ray's and Tune's start and the report included): "
        + (
            ", ".join(
                f"{run['row']} seed {run['seed']} {run['load_average']:.1f}, {run['driver_seconds']:.0f} s"
                for run in runs
            )
            or "none run"
        )
        + ".",
    ]
    for row in rows:
        row_runs = [run for run in runs if run["row"] == row]
        lines += ["", f"## {row}", ""]
        if row_runs:
            run = row_runs[0]
            shown = ", ".join(f"{name}={value}" for name, value in run["settings"].items())
            lines += [f"`{run['config']}`: {shown}; budget {run['budget_env_steps']:,} env steps.", ""]
        lines += row_table(row_runs, seeds, target)
    return "\n".join(lines) + "\n"


def machine() -> dict[str, Any]:
    return {
        "processor": platform.processor() or platform.machine(),
        "cpus": os.cpu_count(),
        "torch": torch.__version__,
        "ray": ray.__version__,
        "python": platform.python_version(),
    }


def settings_of(spec_path: Path, algorithm: str) -> tuple[str, dict[str, Any]]:
    """How the row's config is made and the settings the table names, read from the run's own config."""
    spec = load_spec(spec_path)
    (trial,) = spec.trials
    config = build_algorithm_config(trial, resources=spec.resources, eval_episodes=spec.eval_episodes)
    made = f"{type(config).__name__}.from_preset({trial.preset!r})" if trial.preset else f"{type(config).__name__}()"
    names = (*SHOWN_SETTINGS.get(algorithm, ()), *ENV_RUNNER_SETTINGS)
    return made, {name: getattr(config, name) for name in names}


def check_resumable(results: dict[str, Any], protocol: dict[str, Any], path: Path) -> None:
    """Resumed runs must share the protocol of the finished ones, or their rows would not compare."""
    if results["protocol"] != protocol:
        changed = sorted(key for key in protocol if results["protocol"].get(key) != protocol[key])
        sys.exit(f"{path}: its runs used other settings ({', '.join(changed)}); resume with the same options")


def write_results(results: dict[str, Any], out: Path, rows: list[str], seeds: list[int]) -> None:
    out.mkdir(parents=True, exist_ok=True)
    partial = out / f"{RESULTS_JSON}.partial"
    partial.write_text(json.dumps(results, indent=1))
    partial.replace(out / RESULTS_JSON)  # an interruption never leaves half a file
    (out / RESULTS_MD).write_text(markdown(results, rows, seeds))


def train_one(
    document: dict[str, Any], row: str, algorithm: str, seed: int, storage: Path, resume: bool
) -> dict[str, Any] | None:
    """Runs one (row, seed) with the Tune runner; its record, or None when the trial failed."""
    name = document["name"]
    experiment_dir = storage / name
    if experiment_dir.exists():
        if not resume:
            sys.exit(f"{experiment_dir} exists: pass --resume to rerun it from scratch, or another --storage")
        print(f"{name}: interrupted before; restarting it from scratch", flush=True)
        shutil.rmtree(experiment_dir)
    storage.mkdir(parents=True, exist_ok=True)
    spec_path = storage / f"{name}.yaml"
    spec_path.write_text(yaml.safe_dump(document, sort_keys=False))
    made, settings = settings_of(spec_path, algorithm)
    load_average = os.getloadavg()[0]
    started = time.perf_counter()
    summary = run_experiment(spec_path, storage=storage)
    driver_seconds = time.perf_counter() - started
    if summary.num_errors:
        print(f"{name}: the trial failed (see {experiment_dir}); --resume reruns it", flush=True)
        return None
    (run,) = load_experiment(experiment_dir).runs
    curve = curve_of(run.records)
    if not ended(curve, document["budget_env_steps"], document["evaluation"]["stop_at_return"]):
        # Tune returns without an error when it is stopped (Ctrl-C): what ran is no result, and no other run starts.
        reached = f"{curve[-1]['env_steps']:,.0f} env steps" if curve else "no evaluation"
        sys.exit(f"{name}: stopped before its end ({reached}); the finished runs are kept, --resume reruns it")
    return {
        "row": row,
        "seed": seed,
        "config": made,
        "settings": settings,
        "budget_env_steps": document["budget_env_steps"],
        "curve": curve,
        "driver_seconds": driver_seconds,
        "load_average": load_average,
        "machine": machine(),
        "experiment_dir": str(experiment_dir),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--rows-from", type=Path, help=f"take the rows (algorithms) of this experiment file; the rest is {SPEC.name}'s"
    )
    parser.add_argument("--rows", help="comma-separated algorithm labels (default: every row)")
    parser.add_argument("--seeds", default="0,1,2", help="comma-separated")
    parser.add_argument("--budget-scale", type=float, default=1.0, help="multiplies every row's budget (smoke runs)")
    parser.add_argument("--env", help="another environment than the file's (the presets stay)")
    parser.add_argument("--eval-interval", type=int, help="env steps between evaluations (default: the file's)")
    parser.add_argument("--eval-episodes", type=int, help="episodes per evaluation (default: the file's)")
    parser.add_argument("--target", type=float, default=0.8)
    parser.add_argument("--resume", action="store_true", help="keep the finished runs of --out, run the others")
    parser.add_argument("--out", type=Path, default=REPO / "benchmarks" / "results")
    parser.add_argument("--storage", type=Path, help="Tune's experiment directories (default: results/time_to_solve)")
    args = parser.parse_args()

    document = yaml.safe_load(SPEC.read_text())
    if args.rows_from:
        document["algorithms"] = yaml.safe_load(args.rows_from.read_text())["algorithms"]
    try:
        algorithms = file_rows(document)
    except ValueError as error:
        parser.error(f"{args.rows_from or SPEC}: {error}")
    rows = args.rows.split(",") if args.rows else list(algorithms)
    unknown = [row for row in rows if row not in algorithms]
    if unknown:
        parser.error(f"unknown rows {unknown}; allowed: {', '.join(algorithms)}")
    seeds = [int(seed) for seed in args.seeds.split(",")]
    storage = (args.storage or REPO / "results" / "time_to_solve").resolve()
    documents = {
        (row, seed): run_document(
            document,
            row,
            seed,
            max(1, round(ALGORITHM_BUDGETS[algorithms[row]] * args.budget_scale)),
            env=args.env,
            eval_interval=args.eval_interval,
            eval_episodes=args.eval_episodes,
            target=args.target,
        )
        for seed in seeds
        for row in rows
    }
    first = next(iter(documents.values()))
    protocol = {
        "spec": str(SPEC.relative_to(REPO)),
        **({"rows_from": str(args.rows_from)} if args.rows_from else {}),
        "env": first["environments"][0]["name"],
        "target": args.target,
        "eval_interval_env_steps": first["evaluation"]["interval_env_steps"],
        "eval_episodes": first["evaluation"]["episodes"],
        "eval_explore": first["evaluation"].get("explore", True),
        "eval_counted": True,  # each env's first episodes (ed52a7a); results without the key kept the first to end
        "budget_scale": args.budget_scale,
    }
    path = args.out / RESULTS_JSON
    if path.exists() and not args.resume:
        sys.exit(f"{path} exists: pass --resume to keep its finished runs, or another --out")
    results = json.loads(path.read_text()) if path.exists() else {"protocol": protocol, "runs": []}
    check_resumable(results, protocol, path)
    done = {(run["row"], run["seed"]) for run in results["runs"]}

    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    failed = []
    for (row, seed), run_doc in documents.items():
        if (row, seed) in done:
            continue
        record = train_one(run_doc, row, algorithms[row], seed, storage, args.resume)
        if record is None:
            failed.append(f"{row} seed {seed}")
            continue
        results["runs"].append(record)
        write_results(results, args.out, rows, seeds)
        hit = first_reaching(record["curve"], args.target)
        print(f"{row} seed {seed}: {'not reached' if hit is None else hit}", flush=True)
    write_results(results, args.out, rows, seeds)
    print((args.out / RESULTS_MD).read_text())
    if failed:
        sys.exit(f"failed: {', '.join(failed)}; --resume reruns them")


if __name__ == "__main__":
    main()
