"""The plan of an experiment, printed before Ray starts: trials, env steps, trials at once, a wall-clock estimate.

The estimate divides each trial's budget by its algorithm's training
throughput measured on the project's two-core machine
(``benchmarks/results/throughput.md``, MiniGrid-DoorKey-6x6, each algorithm's
default EnvRunners, both cores busy) and scales the sum by the CPUs the
experiment keeps busy (trials at once x CPUs per trial) against those two:
two one-CPU trials at once take about as long as one two-CPU trial after the
other. An off-policy trial's rate is scaled by the measured rows' replay ratio
over its own (its updates are most of its time: SOC at 64 on DoorKey ran about
half the rate at 32), and by its batch's cost per trained transition against
theirs (an update's fixed cost is spread over more transitions). It counts training only (not evaluation or checkpoints) and
holds for that machine: another machine or environment gives another time.
A search with ASHA also gets the share of the budget its trials train on if
ASHA cuts as it aims to.
"""

from __future__ import annotations

import itertools
import os
from collections.abc import Mapping

from soc_rllib.algorithms.presets import PRESETS, preset
from soc_rllib.experiments.report.tables import evaluation_mode
from soc_rllib.experiments.spec import ExperimentSpec
from soc_rllib.experiments.trial_config import build_algorithm_config
from soc_rllib.experiments.trials import Trial

THROUGHPUT_SOURCE = "benchmarks/results/throughput.md"
MEASURED_ENV_STEPS_PER_S: Mapping[str, float] = {
    "SOC": 693,
    "OC": 990,
    "A2C": 590,
    "A2C-RIM": 368,
    "PPO-LSTM": 79,
    "PPO-LSTM-MiniGrid": 545,
}
"""Training env steps/s per row of ``THROUGHPUT_SOURCE`` (a test checks that the two agree)."""
MEASURED_REPLAY_RATIO = 32.0
"""The replay ratio of the off-policy rows of ``THROUGHPUT_SOURCE`` (a test checks the file says so)."""
MEASURED_BATCH = 64 * 20
"""The transitions per update of the off-policy rows of ``THROUGHPUT_SOURCE`` (a test checks the file says so)."""
UPDATE_FIXED_TRANSITIONS = 1520
"""An update's fixed cost in transitions' worth: about 38 ms whatever the batch, plus 25 us per transition
(``benchmarks/results/soc_speed.md``, one SOC update at 16-256 sequences). So an update trains a transition at a
cost proportional to ``(UPDATE_FIXED_TRANSITIONS + batch) / batch``: at 128 and 256 sequences 0.73x and 0.59x the
measured rows', where ``update_batch_speed.md`` measured 0.74x and 0.61x of their seconds per env step."""
MEASURED_CPUS = 2
"""The CPUs that every row of ``THROUGHPUT_SOURCE`` kept busy."""
THROUGHPUT_ROW: Mapping[str, str] = {
    "SOC": "SOC",
    "OC": "OC",
    "A2C": "A2C",
    "A2C-RIM": "A2C-RIM",
    # Recurrent SAC is SOC's code path with one option and OC's unfactored core; it has no row of its own.
    "SAC": "OC",
    "PPO": "PPO-LSTM",
    "PPO-MiniGrid": "PPO-LSTM-MiniGrid",
    "RLlib-SAC": None,
}
"""The measured row each algorithm name of an experiment file is estimated with (None: not measured there, so
an experiment that runs it gets no estimate)."""


PRESET_KEYS = tuple(sorted({key for name in PRESETS for key in preset(name)} - {"env"}))
"""The settings a thesis preset sets: what the plan prints of a trial that runs without one."""


def settings_without_preset(spec: ExperimentSpec) -> list[str]:
    """One line per row of trials with no preset: the values of ``PRESET_KEYS`` it runs with (defaults, overrides)."""
    lines = {}
    for trial in spec.trials:
        if trial.preset is None and trial.algorithm not in lines:
            config = build_algorithm_config(trial, resources=spec.resources, eval_episodes=spec.eval_episodes)
            values = " ".join(f"{key}={getattr(config, key)!r}" for key in PRESET_KEYS if hasattr(config, key))
            lines[trial.algorithm] = f"    {trial.algorithm}: {values}"
    return list(lines.values())


def trial_cpus(spec: ExperimentSpec, trial: Trial) -> float:
    """CPUs of one trial's placement group: the algorithm's own request (driver and EnvRunners)."""
    config = build_algorithm_config(trial, resources=spec.resources, eval_episodes=spec.eval_episodes)
    return config.algo_class.default_resource_request(config).required_resources.get("CPU", 0.0)


def trials_at_once(spec: ExperimentSpec, cpus: int) -> tuple[int, float]:
    """(trials that run at once on ``cpus`` CPUs, CPUs of the largest trial); 0 when that trial does not fit."""
    per_trial = max(trial_cpus(spec, trial) for trial in spec.trials)
    fit = int(cpus // per_trial) if per_trial else spec.num_trials
    return min(fit, spec.num_trials, spec.max_concurrent_trials or spec.num_trials), per_trial


def unmeasured(spec: ExperimentSpec) -> list[str]:
    """The spec's algorithm names that ``THROUGHPUT_SOURCE`` has no row for: no estimate covers them."""
    return [name for name in dict.fromkeys(t.algorithm_name for t in spec.trials) if THROUGHPUT_ROW[name] is None]


def trial_env_steps_per_s(spec: ExperimentSpec, trial: Trial) -> float:
    """The trial's estimated training rate on the measured machine: its row's, scaled by its replay ratio and by
    what its batch size does to the cost of each trained transition (the off-policy rows train most of the time)."""
    rate = MEASURED_ENV_STEPS_PER_S[THROUGHPUT_ROW[trial.algorithm_name]]
    config = build_algorithm_config(trial, resources=spec.resources, eval_episodes=spec.eval_episodes)
    replay_ratio = getattr(config, "replay_ratio", None)  # the off-policy algorithms' (SOCConfig's) setting
    if not replay_ratio:
        return rate
    return (
        rate
        * MEASURED_REPLAY_RATIO
        / replay_ratio
        * transition_cost(MEASURED_BATCH)
        / transition_cost(config.train_batch_size_per_learner)
    )


def transition_cost(batch: int) -> float:
    """An update's cost per trained transition at ``batch`` transitions, in units of one transition's own work."""
    return (UPDATE_FIXED_TRANSITIONS + batch) / batch


def estimated_seconds(
    spec: ExperimentSpec,
    at_once: int,
    cpus_per_trial: float,
    *,
    trials: list[Trial] | None = None,
    samples: int | None = None,
) -> float:
    """Training seconds of ``trials`` (all the spec's if None), each run on ``samples`` search points (all of
    them if None), ``at_once`` trials of ``cpus_per_trial`` CPUs in parallel."""
    if samples is None:
        samples = spec.search.num_samples if spec.search else 1
    serial = sum(
        spec.budget_env_steps / trial_env_steps_per_s(spec, trial)
        for trial in (spec.trials if trials is None else trials)
    )
    return samples * serial * MEASURED_CPUS / (at_once * cpus_per_trial)


def estimate_left(
    spec: ExperimentSpec, carried_keys: set[str], samples_left: int | None, cpus: int | None = None
) -> str:
    """The estimate of what a carried-over run has left to train: the plan's estimate counts every trial."""
    at_once, per_trial = trials_at_once(spec, cpus or os.cpu_count() or 1)
    if not at_once:
        return "no estimate of what is left (a trial does not fit this machine)"
    missing = unmeasured(spec)
    if missing:
        return f"no estimate of what is left ({', '.join(missing)}: no measured speed)"
    left = [trial for trial in spec.trials if trial.trial_key not in carried_keys] if spec.search is None else None
    if left == [] or samples_left == 0:
        return "nothing left to train"
    seconds = estimated_seconds(spec, at_once, per_trial, trials=left, samples=samples_left)
    return f"what is left: about {format_duration(seconds)} of training"


def asha_rungs(grace_period: int, reduction_factor: float, budget: int) -> list[int]:
    """The env steps at which ASHA judges a trial: the grace period times each power of the factor, below the budget.

    As Ray's ``ASHAScheduler`` lays them (one bracket): a rung at the budget itself stops nothing.
    """
    rungs, rung = [], float(grace_period)
    while rung < budget:
        rungs.append(int(rung))
        rung *= reduction_factor
    return rungs


def asha_share(grace_period: int, reduction_factor: float, budget: int) -> float:
    """The share of the budget a trial trains on average if ASHA lets one in ``reduction_factor`` past each rung.

    What ASHA aims at; the first trials of a search, with no others at their rungs yet, go further.
    """
    bounds = [0, *asha_rungs(grace_period, reduction_factor, budget), budget]
    trained = sum(
        (end - start) / reduction_factor**passed for passed, (start, end) in enumerate(itertools.pairwise(bounds))
    )
    return trained / budget


def format_duration(seconds: float) -> str:
    """``42 s``, ``17 min``, ``3 h 05 min``: the precision an estimate deserves."""
    if seconds < 60:
        return f"{seconds:.0f} s"
    minutes = round(seconds / 60)
    if minutes < 60:
        return f"{minutes} min"
    return f"{minutes // 60} h {minutes % 60:02d} min"


def search_summary(spec: ExperimentSpec) -> str:
    """How the search samples, what it maximises, and what cuts trials short."""
    search = spec.search
    how = (
        f"Optuna's TPE, {search.num_samples} points, each trained on every seed and judged by the mean over them"
        if search.algorithm == "optuna"
        else f"random, {search.num_samples} samples at every grid point and seed"
    )
    if search.start_points:
        how += f", {len(search.start_points)} of them the file's start_points, trained first"
    repeated = search.algorithm == "optuna" and len(spec.seeds) > 1
    scheduler = (
        f"; ASHA stops weak {'points' if repeated else 'trials'} from "
        f"{search.grace_period_env_steps or spec.eval_interval_env_steps:,} env steps "
        f"(reduction factor {search.reduction_factor:g}"
        + (f", a point judged on all its {len(spec.seeds)} seeds together)" if repeated else ")")
        if search.scheduler == "asha"
        else ""
    )
    return f"{how}, maximising {search.objective} over {', '.join(search.space)}{scheduler}"


def task_change_lines(spec: ExperimentSpec) -> list[str]:
    """One line per environment whose trials change task, naming each change and its env_config."""
    lines, seen = [], set()
    for trial in spec.trials:
        if not trial.env_schedule or trial.environment in seen:
            continue
        seen.add(trial.environment)
        changes = "; ".join(
            f"after {change['after_episodes']:,} training episodes, env_config {change['env_config']}"
            for change in trial.env_schedule
        )
        lines.append(f"  changes of task on {trial.environment}: {changes}")
    return lines


def plan(spec: ExperimentSpec, cpus: int | None = None) -> str:
    """The dry-run summary: trials, env-step budget, the grid's labels, trials at once and the estimated time.

    ``cpus`` defaults to this machine's CPU count.
    """
    cpus = cpus or os.cpu_count() or 1
    algorithms = list(dict.fromkeys(trial.algorithm for trial in spec.trials))
    environments = list(dict.fromkeys(trial.environment for trial in spec.trials))
    seeds = spec.seeds
    at_once, per_trial = trials_at_once(spec, cpus)
    cap = f", max_concurrent_trials {spec.max_concurrent_trials}" if spec.max_concurrent_trials else ""
    lines = [
        f"{spec.source}: experiment {spec.name!r}",
        f"  trials: {spec.num_trials} ({len(algorithms)} algorithms x {len(environments)} environments"
        f" x {len(seeds)} seeds" + (f" x {spec.search.num_samples} samples" if spec.search else "") + ")",
        f"  env steps: {spec.budget_env_steps:,} per trial, {spec.total_env_steps:,} in total",
        (
            f"  evaluation: every {spec.eval_interval_env_steps:,} env steps, {spec.eval_episodes} episodes, "
            f"{evaluation_mode(spec.eval_explore)}"
            + (
                f"; a trial ends at its first evaluation return >= {spec.eval_stop_at_return:g}"
                if spec.eval_stop_at_return is not None
                else ""
            )
        ),
        f"  algorithms: {', '.join(algorithms)}",
        f"  environments: {', '.join(environments)}",
        f"  trials at once: {at_once} (up to {per_trial:g} CPUs per trial, {cpus} CPUs on this machine{cap})",
    ]
    if spec.search:
        lines.append(f"  search: {search_summary(spec)}")
    lines += task_change_lines(spec)
    unpreset = settings_without_preset(spec)
    if unpreset:
        lines += ["  without a preset, the library's defaults (and the file's training settings):", *unpreset]
    missing = unmeasured(spec)
    if at_once and missing:
        lines.append(
            f"  estimated wall-clock: none: {THROUGHPUT_SOURCE} has no measured speed for {', '.join(missing)}"
        )
    elif at_once:
        rates = ", ".join(
            f"{name} {MEASURED_ENV_STEPS_PER_S[THROUGHPUT_ROW[name]]:g}"
            for name in dict.fromkeys(trial.algorithm_name for trial in spec.trials)
        )
        seconds = estimated_seconds(spec, at_once, per_trial)
        lines.append(
            f"  estimated wall-clock: {format_duration(seconds)} of training "
            f"(an estimate for the two-core machine of {THROUGHPUT_SOURCE}: {rates} env steps/s on "
            f"MiniGrid-DoorKey-6x6, off-policy rows at replay ratio {MEASURED_REPLAY_RATIO:g} and batch "
            f"{MEASURED_BATCH:,}, scaled to each trial's; evaluation and checkpoints not counted)"
        )
        if spec.search and spec.search.scheduler == "asha":
            grace = spec.search.grace_period_env_steps or spec.eval_interval_env_steps
            factor, budget = spec.search.reduction_factor, spec.budget_env_steps
            share = asha_share(grace, factor, budget)
            rungs = ", ".join(f"{rung:,}" for rung in asha_rungs(grace, factor, budget))
            lines.append(
                f"    with ASHA passing 1 in {factor:g} at each rung ({rungs} env steps): {share:.0%} of the env "
                f"steps, about {format_duration(seconds * share)}"
            )
    else:
        lines.append(
            f"  estimated wall-clock: none: a trial needs {per_trial:g} CPUs and this machine has {cpus}, "
            "so it cannot start here (run it on a cluster, or lower resources.num_env_runners)"
        )
    return "\n".join(lines)
