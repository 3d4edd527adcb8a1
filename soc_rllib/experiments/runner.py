"""Runs an experiment file with Ray Tune: one trial per grid point, checkpointed, resumable.

Each trial is the function trainable ``train_trial``: it builds the trial's
RLlib algorithm, trains it to the env-step budget, evaluates every
``eval_interval_env_steps`` and reports one result per evaluation to Tune (the
keys and their meaning are in ``result_keys``), with a checkpoint every
``checkpoint_every_evaluations`` reports. A restarted trial (Tune's failure
retries or ``--resume``) continues from its last checkpoint, env-step counter
included.

A new run can carry over the complete trials of an earlier run of the same
plan (``carry_from``: its directory, or the small files ``report --copy-to`` kept of
it): their params and results are copied under ``carried/`` and only the
other trials run, so that work finished before a session or a cluster was
lost is not repeated. An Optuna search carries its ended points instead (every
seed at its budget, or stopped by the scheduler): TPE starts from them and
samples only the points left. Carry over only from a run of the same code: a
resume, and each carried trial, is checked against the settings its preset gave
it then (``trial_config.resolved_settings``), not only its preset's name.
"""

from __future__ import annotations

import itertools
import json
import math
import os
import shutil
import tempfile
import time
from dataclasses import asdict, dataclass, field
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
from ray import tune

from soc_rllib.algorithms.threads import set_learner_threads
from soc_rllib.experiments import result_keys as keys
from soc_rllib.experiments.metrics import auc_normalised
from soc_rllib.experiments.planning import asha_rungs, estimate_left, format_duration, plan
from soc_rllib.experiments.point_asha import PointASHA, PointASHAState, finite_mean
from soc_rllib.experiments.report import (
    PARAMS_FILE,
    RESULT_FILE,
    SPEC_FILE,
    build_report,
    load_experiment,
    mean_of_last,
    runs_by_point,
)
from soc_rllib.experiments.spec import ExperimentSpec, SpecError, load_spec
from soc_rllib.experiments.storage import display, exists, is_uri, join, read_text, resolve, safe_label, write_text
from soc_rllib.experiments.task_schedule import TaskSchedule
from soc_rllib.experiments.trial_config import build_algorithm_config, class_defaults, resolved_settings
from soc_rllib.experiments.trials import Trial, trial_key_of, trial_seed

RUNNER_STATE_FILE = "runner_state.json"
TUNER_STATE_FILE = "tuner.pkl"
"""What Tune writes to an experiment directory that ``Tuner.restore`` needs."""
CARRIED_DIR = "carried"
"""Where a new run keeps the trials it carried over from an earlier run (``carry_from``)."""
DEFAULT_STORAGE = "results"
VERBOSE_LEVELS = (0, 1, 2)
"""0: Tune's start banner and the report; 1: also the plan and a line per trial per evaluation; 2: the plan,
Tune's tables and the trial processes' logs."""
DEFAULT_VERBOSE = 1
TUNE_VERBOSITY = {0: 0, 1: 0, 2: 1}
"""Tune's own ``verbose`` per level: its status tables only at level 2."""


@dataclass(frozen=True)
class RunSummary:
    """What a finished (or interrupted) run left: where, how many trials errored, the report."""

    experiment_dir: Path | str
    """A local path, or a URI (its query left out)."""
    num_errors: int
    report: Any


def run_experiment(
    path: str | Path,
    *,
    smoke: bool = False,
    storage: str | Path | None = None,
    resume: bool = False,
    name: str | None = None,
    verbose: int = DEFAULT_VERBOSE,
    carry_from: str | Path | None = None,
) -> RunSummary:
    """Checks the file, then runs (or resumes) it with Tune and writes the report.

    ``storage`` is a local path or a URI Tune's ``storage_path`` takes (``s3://``,
    ``gs://``, any pyarrow filesystem; see ``storage``). ``carry_from`` (a new run only) is a local
    directory of an earlier run of the same plan: its complete trials are kept, not rerun.
    Ray is started only after the whole file has been validated (and, from
    ``verbose`` 1 on, its plan printed); if Ray is already initialised (a test,
    or a ``ray job submit`` driver) that instance is used. A resumed experiment's
    Tune tables and evaluation lines follow the level it started with: Tune restores its run settings.
    """
    if verbose not in VERBOSE_LEVELS:
        raise ValueError(f"verbose must be one of {VERBOSE_LEVELS}, got {verbose!r}")
    spec = load_spec(path, smoke=smoke)
    if name is not None:
        spec = spec.with_name(name)
    storage_path = resolve(storage or DEFAULT_STORAGE)
    experiment_dir = join(storage_path, spec.name)
    shown = display(experiment_dir)
    try:
        _check_storage(spec, experiment_dir, resume)
    except OSError as error:  # an unreachable bucket or a refused credential, before Ray starts
        raise SpecError(f"{spec.source}: storage {display(storage_path)}: {error}") from error
    carried = carry_over(spec, carry_from, resume) if carry_from is not None else Carried()
    if verbose:
        print(plan(spec), f"  results: {shown} (tensorboard --logdir {shown})", sep="\n", flush=True)
        if carried.runs:
            left = estimate_left(spec, {run.trial_key for run in carried.runs}, carried.samples_left(spec))
            print(f"  carried over from {carry_from}: {carried.describe(spec)}; {left}", flush=True)
    if carried.trials_left(spec) == 0:  # nothing left to run: no Ray
        _start_experiment_dir(spec, experiment_dir, carried.runs)
        return RunSummary(experiment_dir=_where(experiment_dir), num_errors=0, report=build_report(experiment_dir))

    import ray

    if not ray.is_initialized():
        # Below level 2 the trial processes' own output stays in Ray's session logs.
        ray.init(log_to_driver=verbose == max(VERBOSE_LEVELS))
    trainable = _trainable(spec)
    if resume:
        tuner = tune.Tuner.restore(experiment_dir, trainable, resume_unfinished=True, resume_errored=True)
    else:
        _start_experiment_dir(spec, experiment_dir, carried.runs)
        tuner = _new_tuner(spec, trainable, storage_path, verbose, carried)
    results = tuner.fit()
    return RunSummary(
        experiment_dir=_where(experiment_dir), num_errors=len(results.errors), report=build_report(experiment_dir)
    )


def _where(experiment_dir: str) -> Path | str:
    return display(experiment_dir) if is_uri(experiment_dir) else Path(experiment_dir)


def _check_storage(spec: ExperimentSpec, experiment_dir: str, resume: bool) -> None:
    """A resume needs Tune's state there, planning the same trials; a new run needs a new directory."""
    shown = display(experiment_dir)
    if resume and not exists(join(experiment_dir, TUNER_STATE_FILE)):
        raise SpecError(f"{spec.source}: nothing to resume at {shown} (no Tune experiment state there)")
    if not resume and exists(experiment_dir):
        raise SpecError(
            f"{spec.source}: {shown} already exists; pass --resume to continue it, "
            "or --name (or --storage) to start another experiment"
        )
    if resume:
        _check_unchanged(spec, experiment_dir)


RESUME_SETTINGS = (
    "budget_env_steps",
    "eval_interval_env_steps",
    "eval_episodes",
    "eval_explore",
    "eval_stop_at_return",
)
"""Run settings a resume must share with the start: Tune restores the stored ones, whatever the file says now."""


def _first_difference(
    spec: ExperimentSpec, experiment_dir: str, *, more_samples: bool = False, settings_of: set[str] | None = None
) -> str | None:
    """Where the directory's stored plan differs from the file's: a trial, or a run setting; None if nowhere.

    Settings an older experiment directory did not store are not compared. ``more_samples``: the search may
    sample more (or fewer) points than the stored one; its space, objective and scheduler must still be the same.
    ``settings_of``: the trials whose resolved settings (their presets' values) must be the same; all if None.
    """
    stored = json.loads(read_text(join(experiment_dir, SPEC_FILE)))
    planned = {trial["trial_key"]: trial for trial in stored["trials"]}
    current = {trial.trial_key: trial.to_dict() for trial in spec.trials}
    changed = sorted(set(planned) ^ set(current)) or sorted(
        key for key in current if not _same_trial(planned[key], current[key])
    )
    changed += [key for key in RESUME_SETTINGS if key in stored and stored[key] != getattr(spec, key)]
    if not changed:
        changed += _changed_settings(stored, spec, settings_of)
    if "search" in stored and _search_document(stored["search"], more_samples) != _search_document(
        _search_as_stored(spec), more_samples
    ):
        changed.append("search")
    return changed[0] if changed else None


RESOLVED_SETTINGS = "resolved_settings"
"""``experiment_spec.json``'s key for each trial's ``resolved_settings``."""
CLASS_DEFAULTS = "class_defaults"
"""``experiment_spec.json``'s key for each planned algorithm's ``class_defaults``, which they are measured from."""


def _changed_settings(stored: dict[str, Any], spec: ExperimentSpec, keys: set[str] | None) -> list[str]:
    """The trials (of ``keys``; all if None) whose settings differ from those the stored plan resolved, each
    with what changed: a preset's value, or (where the plan stored them) a default of the config class.

    A directory stored before the resolved settings were (or the class defaults) does not compare them. A
    default that only one side has (one RLlib added or dropped) is not compared either.
    """
    resolved = stored.get(RESOLVED_SETTINGS)
    if resolved is None:
        return []
    defaults_then = stored.get(CLASS_DEFAULTS, {})
    planned = {trial.algorithm_name for trial in spec.trials}
    defaults_now = {name: class_defaults(name) for name in planned if name in defaults_then}
    changed = []
    for trial in spec.trials:
        if keys is not None and trial.trial_key not in keys:
            continue
        then, now = defaults_then.get(trial.algorithm_name, {}), defaults_now.get(trial.algorithm_name, {})
        shared = then.keys() & now.keys()
        before = {**{name: then[name] for name in shared}, **resolved.get(trial.trial_key, {})}
        after = {**{name: now[name] for name in shared}, **resolved_settings(trial)}
        differing = sorted(name for name in before.keys() | after.keys() if before.get(name) != after.get(name))
        if differing:
            what = ", ".join(f"{name} {_shown(before, name)} -> {_shown(after, name)}" for name in differing)
            changed.append(f"{trial.trial_key}: {what} (its preset or the code changed)")
    return changed


def _shown(settings: dict[str, Any], name: str) -> str:
    return repr(settings[name]) if name in settings else "default"


def _same_trial(stored: dict[str, Any], current: dict[str, Any]) -> bool:
    """Whether a stored trial is the current one. A field added since it was stored (``env_modules``) matches
    when the current trial leaves it empty, which is what the older code ran with."""
    return all(
        stored[name] == value if name in stored else value in ([], {}, None) for name, value in current.items()
    ) and set(stored) <= set(current)


def _search_as_stored(spec: ExperimentSpec) -> dict[str, Any] | None:
    """The spec's search as ``experiment_spec.json`` keeps it (JSON's lists for tuples).

    An empty ``start_points`` is left out, so that a search stored before the key existed still matches.
    """
    if spec.search is None:
        return None
    stored = json.loads(json.dumps(asdict(spec.search)))
    if not stored["start_points"]:
        del stored["start_points"]
    return stored


def _search_document(search: dict[str, Any] | None, more_samples: bool) -> dict[str, Any] | None:
    if search is None or not more_samples:
        return search
    return {key: value for key, value in search.items() if key != "num_samples"}


def _check_unchanged(spec: ExperimentSpec, experiment_dir: str) -> None:
    """A resumed experiment must plan the same trials, with the same budget and evaluation, it started with."""
    difference = _first_difference(spec, experiment_dir)
    if difference is not None:
        raise SpecError(
            f"{spec.source}: the file no longer plans the trials of {display(experiment_dir)} "
            f"(first difference: {difference}); resume with the file and code it started from"
        )


@dataclass(frozen=True)
class Carried:
    """What a new run keeps of an earlier one: its ended runs and, for an Optuna search, their points.

    ``points`` are TPE's parameters (Tune's flattened ``search/KEY`` names) of the points whose every seed
    ended, and ``objectives`` the mean over those seeds of each run's last objective: what Tune's
    ``Repeater`` would have told the searcher had the points run in this experiment.
    """

    runs: list = field(default_factory=list)
    points: list[dict[str, Any]] = field(default_factory=list)
    objectives: list[float] = field(default_factory=list)

    def points_left(self, spec: ExperimentSpec) -> int:
        """How many more points a search samples: its ``num_samples`` less the carried ones."""
        return max(0, spec.search.num_samples - len(self.points))

    def start_points_left(self, spec: ExperimentSpec) -> list[dict[str, Any]]:
        """The file's start points that no carried point matches on the keys they give: TPE trains these first."""
        return [
            start
            for start in spec.search.start_points
            if not any(
                all(point.get(f"search/{key}") == value for key, value in start.items()) for point in self.points
            )
        ]

    def rung_objectives(self, spec: ExperimentSpec, rung_steps: list[int]) -> dict[int, list[float]]:
        """Per rung, the mean objective there of each carried point that reached it on every seed: what a
        scheduler judging this run's points cuts against, as if the carried points had run in it."""
        objectives: dict[int, list[float]] = {rung: [] for rung in rung_steps}
        if spec.search is None:
            return objectives
        for by_seed in runs_by_point(self.runs).values():
            for rung in rung_steps:
                reached = [run.first_reached(spec.search.objective, rung) for run in by_seed.values()]
                if len(reached) == len(spec.seeds) and None not in reached:
                    objectives[rung].append(finite_mean(reached))
        return objectives

    def samples_left(self, spec: ExperimentSpec) -> int | None:
        """A search's points left to sample (None for a grid, whose carried trials are told by key)."""
        return None if spec.search is None else self.points_left(spec)

    def trials_left(self, spec: ExperimentSpec) -> int:
        if spec.search is None:
            return len(spec.trials) - len(self.runs)
        return self.points_left(spec) * len(spec.seeds)

    def describe(self, spec: ExperimentSpec) -> str:
        if spec.search is None:
            return f"{len(self.runs)} complete trial(s), not rerun"
        starts = len(self.start_points_left(spec))
        ended_starts = len(spec.search.start_points) - starts
        return (
            f"{len(self.points)} ended point(s) on every seed ({len(self.runs)} trials), not rerun; "
            f"TPE starts from them and samples {self.points_left(spec)} more"
            + (f", {starts} of them the file's start points" if starts else "")
            + (
                f"; the file's start points that ended already ({ended_starts}) are not trained again"
                if ended_starts
                else ""
            )
        )


def carry_over(spec: ExperimentSpec, carry_from: str | Path, resume: bool = False) -> Carried:
    """What carries over from ``carry_from``, an earlier run of the same plan, checked before Ray starts."""
    earlier = Path(carry_from)
    if resume:
        raise SpecError(f"{spec.source}: carry_from is for a new run; a resumed one keeps the trials it has")
    if spec.search is not None and spec.search.algorithm != "optuna":
        raise SpecError(
            f"{spec.source}: a random search samples its trials afresh, so none carry over; "
            "carry_from is for grids and Optuna searches"
        )
    if not (earlier / SPEC_FILE).is_file():
        raise SpecError(f"{spec.source}: carry_from {earlier}: no {SPEC_FILE} there (not an experiment directory)")
    searched = spec.search is not None
    stored = json.loads((earlier / SPEC_FILE).read_text(encoding="utf-8"))
    if searched and stored.get("search") is None:
        raise SpecError(f"{spec.source}: carry_from {earlier} was not a search (or predates stored searches)")
    difference = _first_difference(spec, str(earlier), more_samples=searched, settings_of=set())
    if difference is not None:
        raise SpecError(
            f"{spec.source}: carry_from {earlier} planned other trials (first difference: {difference}); "
            "only the trials of the same plan carry over"
        )
    experiment = load_experiment(earlier)
    carried = _carried_points(spec, experiment.ended_runs()) if searched else Carried(experiment.complete_runs())
    changed = _changed_settings(stored, spec, {run.trial_key for run in carried.runs})
    if changed:
        raise SpecError(
            f"{spec.source}: carry_from {earlier} ran a trial with other settings than it has now ({changed[0]}); "
            "remove the changed trials' directories from it to run them again"
        )
    return carried


def _carried_points(spec: ExperimentSpec, ended: list) -> Carried:
    """The ended runs of the points that ended on every seed of the file, with each point's mean objective.

    A point some seed of which did not end (an interrupted trial) is left out whole: TPE samples anew.
    """
    runs, points, objectives = [], [], []
    for point, by_seed in runs_by_point(ended).items():
        objective = mean_of_last(list(by_seed.values()), spec.search.objective)
        if set(by_seed) != set(spec.seeds) or not np.isfinite(objective):  # all NaN tells TPE nothing
            continue
        runs.extend(by_seed.values())
        points.append({f"search/{key}": value for key, value in json.loads(point).items()})
        objectives.append(objective)
    return Carried(runs, points, objectives)


def _start_experiment_dir(spec: ExperimentSpec, experiment_dir: str, carried: list) -> None:
    """The plan, and each carried run's params and results under ``carried/``, where the report finds them."""
    write_spec(spec, experiment_dir)
    for run in carried:
        for file_name in (PARAMS_FILE, RESULT_FILE):
            text = (run.directory / file_name).read_text(encoding="utf-8")
            write_text(join(experiment_dir, CARRIED_DIR, run.directory.name, file_name), text)


def _trainable(spec: ExperimentSpec):
    """``train_trial`` with the spec's trials bound by key, and per-trial resources."""
    trials = {trial.trial_key: trial.to_dict() for trial in spec.trials}
    return tune.with_resources(
        tune.with_parameters(train_trial, trials=trials), resources=partial(trial_resources, trials=trials)
    )


def write_spec(spec: ExperimentSpec, experiment_dir: str) -> None:
    """The planned trials, so that a report can name the ones that never ran."""
    document = {
        "name": spec.name,
        "source": spec.source,
        "budget_env_steps": spec.budget_env_steps,
        "auc_versus": spec.auc_versus,
        "eval_interval_env_steps": spec.eval_interval_env_steps,
        "eval_episodes": spec.eval_episodes,
        "eval_explore": spec.eval_explore,
        "eval_stop_at_return": spec.eval_stop_at_return,
        "search": _search_as_stored(spec),
        "trials": [trial.to_dict() for trial in spec.trials],
        RESOLVED_SETTINGS: {trial.trial_key: resolved_settings(trial) for trial in spec.trials},
        CLASS_DEFAULTS: {
            name: class_defaults(name) for name in sorted({trial.algorithm_name for trial in spec.trials})
        },
    }
    write_text(join(experiment_dir, SPEC_FILE), json.dumps(document, indent=1))


class EvaluationLines(tune.Callback):
    """Level 1's progress on the driver: one line per trial per evaluation, then one for the whole experiment.

    The whole's line counts trials done and running and env steps done of the plan's total (a trial carried
    over from ``--carry-from`` at its budget; on ``--resume``, Tune's restored trials at their last results),
    and gives an ETA from the env steps per second this run has measured since its first report.
    """

    def __init__(self, planned_trials: int, total_env_steps: int, budget_env_steps: int, carried_trials: int = 0):
        self.planned_trials = planned_trials
        self.total_env_steps = total_env_steps
        self.budget_env_steps = budget_env_steps
        self.carried_trials = carried_trials
        self.setup()

    def setup(self, **info) -> None:
        """Starts this run's clock. Tune calls it as every fit starts: ``Tuner.restore`` brings back the callback
        pickled when the experiment first started, whose clock would count the hours the run was stopped."""
        self.started = time.monotonic()
        self.first_report: float | None = None  # when this run's first report came
        self.seen: dict[int, int] = {}  # env steps of each trial at its first report in this run

    def on_trial_result(self, iteration, trials, trial, result, **info) -> None:
        print(
            f"{result[keys.TRIAL_KEY]}: {result[keys.ENV_STEPS]:,} env steps, "
            f"eval return {result[keys.EVAL_RETURN]:.3f}, {result[keys.ENV_STEPS_PER_S]:.0f} env steps/s",
            flush=True,
        )
        print(self.progress(trials, trial, result), flush=True)

    def progress(self, trials, current, result) -> str:
        """The experiment's line: trials done and running, env steps done, elapsed and the ETA."""
        done_trials, running, env_steps = self.carried_trials, 0, self.carried_trials * self.budget_env_steps
        measured = 0  # env steps trained in this run since each trial's first report in it
        for trial in trials:
            last = result if trial is current else (trial.last_result or {})
            steps = min(int(last.get(keys.ENV_STEPS, 0) or 0), self.budget_env_steps)
            if trial is not current and trial.status == "TERMINATED":
                done_trials += 1
                steps = steps if last else self.budget_env_steps
            elif trial is current and steps >= self.budget_env_steps:
                done_trials += 1
            elif trial.status == "RUNNING" or trial is current:
                running += 1
            env_steps += steps
            if trial is current or id(trial) in self.seen:  # counted from the trial's own first report
                measured += steps - self.seen.setdefault(id(trial), steps)
        now = time.monotonic()
        if self.first_report is None:
            self.first_report = now
        share = env_steps / self.total_env_steps if self.total_env_steps else 1.0
        line = (
            f"progress: {done_trials}/{self.planned_trials} trials done, {running} running; "
            f"{env_steps:,} of {self.total_env_steps:,} env steps ({share:.0%}); "
            f"{format_duration(now - self.started)} elapsed"
        )
        seconds = now - self.first_report
        if measured <= 0 or seconds <= 0:
            return line + "; ETA after the next report"
        rate = measured / seconds
        left = max(self.total_env_steps - env_steps, 0) / rate
        return line + f"; ETA {format_duration(left)} at the {rate:,.0f} env steps/s measured in this run"


def _new_tuner(spec: ExperimentSpec, trainable, storage_path: str, verbose: int, carried: Carried):
    run_settings = {
        "budget_env_steps": spec.budget_env_steps,
        "eval_interval_env_steps": spec.eval_interval_env_steps,
        "eval_episodes": spec.eval_episodes,
        "eval_explore": spec.eval_explore,
        "eval_stop_at_return": spec.eval_stop_at_return,
        "resources": spec.resources,
        "checkpoint_every_evaluations": spec.checkpoint_every_evaluations,
        "checkpoint_replay_buffer": spec.checkpoint_replay_buffer,
        "grid_keys": list(spec.grid),
        "seeds": list(spec.seeds),
    }
    search = spec.search
    metric = search.objective if search else keys.BEST_METRIC
    optuna = search is not None and search.algorithm == "optuna"
    # One grid_search per axis: Tune expands the product and shows each axis as a column. A searcher takes
    # no grid: Optuna's single algorithm and environment are constants, and its Repeater gives the seeds.
    axes = {
        "algorithm": list(spec.algorithm_labels),
        "environment": list(spec.environment_labels),
        **spec.grid,
        **({} if optuna else {"seed": list(spec.seeds)}),
    }
    if carried.runs and not optuna:
        skip = frozenset(run.trial_key for run in carried.runs)
        param_space = {**_grid_without(axes, skip, run_settings), "run": run_settings}
    else:
        param_space = {
            **{key: values[0] if optuna else tune.grid_search(values) for key, values in axes.items()},
            "run": run_settings,
        }
    scheduler = None
    if search:
        param_space["search"] = {key: _distribution(dist) for key, dist in search.space.items()}
        if search.scheduler == "asha":
            # Its metric and mode are the TuneConfig's.
            grace_period = search.grace_period_env_steps or spec.eval_interval_env_steps
            scheduler = PointASHA(
                time_attr=keys.ENV_STEPS,
                max_t=spec.budget_env_steps,
                grace_period=grace_period,
                reduction_factor=search.reduction_factor,
                seeds_per_point=len(spec.seeds) if optuna else 1,  # a random search samples each seed anew
                earlier=carried.rung_objectives(
                    spec, asha_rungs(grace_period, search.reduction_factor, spec.budget_env_steps)
                ),
            )
    return tune.Tuner(
        trainable,
        param_space=param_space,
        tune_config=tune.TuneConfig(
            metric=metric,
            mode=keys.BEST_MODE,
            search_alg=_optuna_search(spec, metric, carried) if optuna else None,
            num_samples=carried.trials_left(spec) if optuna else search.num_samples if search else 1,
            scheduler=scheduler,
            max_concurrent_trials=spec.max_concurrent_trials,
            trial_dirname_creator=_trial_dirname,
            # A trial process trains the next trial with the same resources: no second import of torch and RLlib.
            reuse_actors=True,
        ),
        run_config=tune.RunConfig(
            name=spec.name,
            storage_path=storage_path,
            failure_config=tune.FailureConfig(max_failures=spec.max_failures),
            checkpoint_config=tune.CheckpointConfig(num_to_keep=spec.checkpoints_to_keep),
            verbose=TUNE_VERBOSITY[verbose],
            callbacks=[
                *(
                    [EvaluationLines(spec.num_trials, spec.total_env_steps, spec.budget_env_steps, len(carried.runs))]
                    if verbose == 1
                    else []
                ),
                *([PointASHAState(scheduler)] if scheduler else []),  # Tune saves no scheduler's state itself
            ],
        ),
    )


POINT_KEY = "grid_point"
"""With trials left out of the grid, Tune's one grid axis: the remaining points, each a dict of the axes."""


def _grid_without(axes: dict[str, list], skip: frozenset[str], run_settings: dict[str, Any]) -> dict[str, Any]:
    """The grid's points less the trials ``skip`` names, each axis still a key of its own in the config.

    A product of grid_search axes cannot leave points out, so the points become one grid axis and each
    axis reads its value from the point, as ``params.json`` and ``trial_key_of`` expect.
    """
    points = [dict(zip(axes, values, strict=True)) for values in itertools.product(*axes.values())]
    remaining = [point for point in points if trial_key_of({**point, "run": run_settings}) not in skip]
    return {
        POINT_KEY: tune.grid_search(remaining),
        **{key: tune.sample_from(partial(_point_value, key)) for key in axes},
    }


def _point_value(key: str, config: dict[str, Any]) -> Any:
    return config[POINT_KEY][key]


OPTUNA_STUDY = "search"
"""The name of the in-memory Optuna study that the start points are queued in and OptunaSearch loads."""


def _optuna_search(spec: ExperimentSpec, metric: str, carried: Carried):
    """Optuna's TPE, each point repeated once per seed.

    Carried points enter the study as trials already evaluated, so that TPE models them before sampling. The
    sampler is seeded with the file's first seed plus the number of carried points: seeded as at the start, a
    continuation still in TPE's random start-up would draw again the points its start drew. The start points
    not carried are queued in the study first: OptunaSearch queues its ``points_to_evaluate`` only when it is
    given no rewards for them, and the carried points come with theirs.
    """
    from optuna import create_study
    from optuna.samplers import TPESampler
    from optuna.storages import InMemoryStorage
    from ray.tune.search import Repeater
    from ray.tune.search.optuna import OptunaSearch

    storage = InMemoryStorage()
    direction = {"max": "maximize", "min": "minimize"}[keys.BEST_MODE]
    queue = create_study(storage=storage, study_name=OPTUNA_STUDY, direction=direction)
    for start in carried.start_points_left(spec):
        queue.enqueue_trial({f"search/{key}": value for key, value in start.items()})
    searcher = OptunaSearch(
        metric=metric,
        mode=keys.BEST_MODE,
        sampler=TPESampler(seed=spec.seeds[0] + len(carried.points)),
        study_name=OPTUNA_STUDY,
        storage=storage,
        points_to_evaluate=carried.points or None,
        evaluated_rewards=carried.objectives or None,
    )
    return Repeater(searcher, repeat=len(spec.seeds), set_index=True)


def _distribution(dist: dict[str, Any]):
    ((kind, args),) = dist.items()
    if kind == "choice":
        return tune.choice(args)
    if kind == "randint":  # both bounds inclusive in our files; Tune excludes the upper one
        return tune.randint(args[0], args[1] + 1)
    return getattr(tune, kind)(*args)


def _trial_dirname(trial) -> str:
    # A grid point's axes (``_grid_without``) are still Tune's placeholders here; the point itself is not.
    config = trial.config.get(POINT_KEY, trial.config) | {"run": trial.config["run"]}
    slug = safe_label(f"{config['algorithm']}_{config['environment']}_seed{trial_seed(config)}")
    return f"{slug[:80]}_{trial.trial_id}"


def _trial_config(config: dict[str, Any], trials: dict[str, dict[str, Any]]):
    """The trial a Tune config points at (its grid axes name it) and the trial's RLlib config."""
    run = config["run"]
    trial = Trial.from_dict(trials[trial_key_of(config)])
    algo_config = build_algorithm_config(
        trial,
        resources=run["resources"],
        eval_episodes=run["eval_episodes"],
        eval_explore=run.get("eval_explore", True),
        sampled=config.get("search"),
        checkpoint_replay_buffer=run.get("checkpoint_replay_buffer"),
    )
    return trial, run, algo_config


def trial_resources(config: dict[str, Any], trials: dict[str, dict[str, Any]]):
    """The trial's placement group: the algorithm's own request (driver, EnvRunners)."""
    _, _, algo_config = _trial_config(config, trials)
    return algo_config.algo_class.default_resource_request(algo_config)


def train_trial(config: dict[str, Any], trials: dict[str, dict[str, Any]]) -> None:
    """Tune function trainable: train one trial to its budget, one report per evaluation."""
    import ray
    from ray.rllib.utils.metrics import (
        ENV_RUNNER_RESULTS,
        EPISODE_LEN_MEAN,
        EPISODE_RETURN_MEAN,
        NUM_ENV_STEPS_SAMPLED_LIFETIME,
        NUM_EPISODES_LIFETIME,
    )

    import soc_rllib  # noqa: F401  (registers the env names in this worker)

    trial, run, algo_config = _trial_config(config, trials)
    budget, interval = run["budget_env_steps"], run["eval_interval_env_steps"]
    reported = keys.trial_keys(algo_config)
    set_learner_threads(algo_config)  # this process is the trial's: its Learner runs here unless num_learners > 0
    algo = algo_config.build_algo()
    evaluations, curve = 0, []
    schedule = TaskSchedule(trial.env_schedule)
    checkpoint = tune.get_checkpoint()
    if checkpoint is not None:
        with checkpoint.as_directory() as directory:
            algo.restore_from_path(directory)
            state = json.loads((Path(directory) / RUNNER_STATE_FILE).read_text())
            evaluations, curve = state["evaluations"], state["curve"]
            schedule = TaskSchedule(trial.env_schedule, state.get("task_changes"))
            schedule.restore(algo)
    node_id = ray.get_runtime_context().get_node_id()
    env_steps = int(algo.metrics.peek((ENV_RUNNER_RESULTS, NUM_ENV_STEPS_SAMPLED_LIFETIME), default=0))
    try:
        while env_steps < budget:
            next_evaluation = min(budget, (env_steps // interval + 1) * interval)
            since_report = keys.IntervalMetrics(algo_config)
            while env_steps < next_evaluation:
                started = time.perf_counter()
                result = algo.train()
                since_report.add(result, time.perf_counter() - started)
                env_steps = int(result[ENV_RUNNER_RESULTS][NUM_ENV_STEPS_SAMPLED_LIFETIME])
                schedule.advance(algo, result, env_steps)
            started = time.perf_counter()
            evaluation = algo.evaluate()
            evaluations += 1
            eval_return = keys.finite_or_nan(evaluation[ENV_RUNNER_RESULTS].get(EPISODE_RETURN_MEAN))
            curve.append([env_steps, eval_return])
            values = {
                **since_report.values(),
                keys.EVAL_RETURN: eval_return,
                keys.AUC_TO_DATE: keys.finite_or_nan(auc_normalised(*zip(*curve, strict=True), env_steps)),
                keys.EVALUATION_S: time.perf_counter() - started,
                keys.EVALUATIONS: evaluations,
                keys.NODE_ID: node_id,
                keys.PID: os.getpid(),
                keys.TRIAL_KEY: trial.trial_key,
            }
            metrics = {key: values[key] for key in reported}
            if schedule.changes:
                metrics[keys.TASK] = schedule.task
                metrics[keys.EPISODES] = int(result[ENV_RUNNER_RESULTS].get(NUM_EPISODES_LIFETIME, 0))
                metrics[keys.TRAIN_EPISODE_LEN] = keys.finite_or_nan(result[ENV_RUNNER_RESULTS].get(EPISODE_LEN_MEAN))
                metrics[keys.TASK_CHANGED_AT_EPISODES] = schedule.applied[-1][0] if schedule.applied else math.nan
            target = run.get("eval_stop_at_return")
            reached = target is not None and values[keys.EVAL_RETURN] >= target  # NaN (no episode) never does
            if evaluations % run["checkpoint_every_evaluations"] == 0 or env_steps >= budget or reached:
                runner_state = {"evaluations": evaluations, "curve": curve, "task_changes": schedule.state()}
                _report_with_checkpoint(algo, metrics, runner_state)
            else:
                tune.report(metrics)
            if reached:
                break
    finally:
        algo.stop()


def _report_with_checkpoint(algo, metrics: dict[str, Any], runner_state: dict[str, Any]) -> None:
    """Reports with a checkpoint: the algorithm and the runner's own state (evaluations so far, the curve)."""
    directory = Path(tempfile.mkdtemp(prefix="soc_rllib_checkpoint_"))
    try:
        algo.save_to_path(directory)
        (directory / RUNNER_STATE_FILE).write_text(json.dumps(runner_state))
        tune.report(metrics, checkpoint=tune.Checkpoint.from_directory(str(directory)))
    finally:
        shutil.rmtree(directory, ignore_errors=True)
