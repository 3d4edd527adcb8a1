"""Reading an experiment directory: the planned trials, one run per trial directory, restarts counted once."""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from soc_rllib.experiments import result_keys as keys
from soc_rllib.experiments import storage
from soc_rllib.experiments.trials import algorithm_label, trial_key_of, trial_seed

SPEC_FILE = "experiment_spec.json"
PARAMS_FILE = "params.json"
RESULT_FILE = "result.json"
CHECKPOINT_GLOB = "checkpoint_*"

COMPLETE, PARTIAL, NO_RESULTS = "complete", "partial", "no results"


def environment_of(trial: Mapping[str, Any]) -> str:
    """A TRIAL dict's environment label (its env name in a spec written without labels)."""
    return str(trial.get("environment", trial.get("env", "?")))


def algorithm_of(trial: Mapping[str, Any]) -> str:
    return str(trial.get("algorithm", "?"))


def as_number(value: Any) -> float | None:
    """``value`` as a float when JSON gave a number (a bool is not one), else None."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return None
    return float(value)


@dataclass(frozen=True)
class TrialRun:
    """One Tune trial directory: its TRIAL dict, its evaluation points (env steps, return units), its results."""

    trial: dict[str, Any]
    directory: Path
    env_steps: np.ndarray
    eval_return: np.ndarray
    malformed_lines: int = 0
    records: tuple[dict[str, Any], ...] = ()

    @property
    def trial_key(self) -> str:
        return str(self.trial.get("trial_key", self.directory.name))

    @property
    def algorithm(self) -> str:
        return algorithm_of(self.trial)

    @property
    def environment(self) -> str:
        return environment_of(self.trial)

    @property
    def seed(self) -> Any:
        return self.trial.get("seed")

    @property
    def last_env_steps(self) -> float:
        """The most env steps any report of this run recorded; NaN when it never reported."""
        return float(np.max(self.env_steps)) if self.env_steps.size else float("nan")

    def status(self, budget_env_steps: float) -> str:
        if not self.env_steps.size:
            return NO_RESULTS
        return COMPLETE if self.last_env_steps >= budget_env_steps else PARTIAL

    def _series(self, key: str) -> np.ndarray:
        values = [as_number(record.get(key)) for record in self.records]
        finite = np.asarray([v for v in values if v is not None], dtype=float)
        return finite[np.isfinite(finite)]

    @property
    def env_steps_per_s(self) -> float:
        """Mean of the run's per-interval training throughput (env steps/s); NaN without one."""
        series = self._series(keys.ENV_STEPS_PER_S)
        return float(series.mean()) if series.size else float("nan")

    def last(self, key: str) -> float:
        """The last finite value of ``key`` in the run's results, NaN without one."""
        series = self._series(key)
        return float(series[-1]) if series.size else float("nan")

    def first_reached(self, key: str, env_steps: float) -> float | None:
        """``key`` in the first result at ``env_steps`` or later (what a scheduler's rung there saw); None when
        the run never got that far, NaN when that result has no finite value."""
        for record in self.records:
            steps = as_number(record.get(keys.ENV_STEPS))
            if steps is not None and steps >= env_steps:
                value = as_number(record.get(key))
                return float("nan") if value is None else float(value)
        return None

    @property
    def checkpoint(self) -> Path | None:
        """The run's latest checkpoint directory (Tune numbers them in order), if it kept one."""
        found = sorted(path for path in self.directory.glob(CHECKPOINT_GLOB) if path.is_dir())
        return found[-1] if found else None


@dataclass
class Experiment:
    """Everything read from an experiment directory."""

    directory: Path
    name: str
    budget_env_steps: float
    auc_versus: str | None
    planned: list[dict[str, Any]]
    runs: list[TrialRun]
    missing: list[dict[str, Any]]
    malformed_lines: int = 0
    ignored_dirs: list[Path] = field(default_factory=list)
    duplicate_dirs: list[Path] = field(default_factory=list)
    unplanned_runs: int = 0
    eval_explore: bool | None = None
    eval_stop_at_return: float | None = None
    location: str | None = None
    """Where the experiment lives when ``directory`` is a local copy of it (a URI, its query left out)."""

    def complete_runs(self) -> list[TrialRun]:
        """The runs that are done: what a later run may keep instead of running again.

        A run is done at its budget, or (``evaluation.stop_at_return``) at its first evaluation at the target,
        where the trial ended on purpose.
        """
        target = self.eval_stop_at_return
        return [
            run
            for run in self.runs
            if run.status(self.budget_env_steps) == COMPLETE
            or (target is not None and run.eval_return.size and float(np.nanmax(run.eval_return)) >= target)
        ]

    def ended_runs(self) -> list[TrialRun]:
        """The complete runs and those a scheduler (ASHA) stopped: Tune marks the last result of those ``done``.

        What an Optuna search carries over: a stopped trial's last objective is what its searcher learnt from.
        """
        complete = self.complete_runs()
        kept = {id(run) for run in complete}
        return complete + [
            run for run in self.runs if id(run) not in kept and run.records and run.records[-1].get("done") is True
        ]

    def where(self, path: Path) -> str:
        """``path`` (below ``directory``) as the user reaches it: in ``location`` when there is one."""
        return storage.join(self.location, path.relative_to(self.directory).as_posix()) if self.location else str(path)


def runs_by_point(runs: Sequence[TrialRun]) -> dict[str, dict[int, TrialRun]]:
    """A search's runs by the point it sampled (its settings as sorted JSON), then by seed."""
    grouped: dict[str, dict[int, TrialRun]] = {}
    for run in runs:
        sampled = json.loads((run.directory / PARAMS_FILE).read_text(encoding="utf-8")).get("search", {})
        grouped.setdefault(json.dumps(sampled, sort_keys=True), {})[run.seed] = run
    return grouped


def mean_of_last(runs: Sequence[TrialRun], key: str) -> float:
    """The mean over ``runs`` of each one's last finite ``key``, NaN when none has one: what Tune's
    ``Repeater`` tells a searcher of a point (its ``nanmean``)."""
    finite = [value for run in runs if math.isfinite(value := run.last(key))]
    return float(np.mean(finite)) if finite else float("nan")


def read_results(path: Path) -> tuple[list[dict[str, Any]], int]:
    """(the valid results, malformed line count) of one ``result.json``.

    A line is malformed when it is not a JSON object with a finite numeric
    ``env_steps``. Blank lines are skipped silently; an absent file gives no results.
    """
    records: list[dict[str, Any]] = []
    malformed = 0
    if not path.is_file():
        return records, 0
    with path.open("r", encoding="utf-8", errors="replace") as handle:
        for line in handle:
            if not line.strip():
                continue
            try:
                record = json.loads(line)
            except ValueError:
                malformed += 1
                continue
            step = as_number(record.get(keys.ENV_STEPS)) if isinstance(record, dict) else None
            if step is None or not math.isfinite(step):
                malformed += 1
                continue
            records.append(record)
    return records, malformed


def _curve(records: Sequence[dict[str, Any]]) -> tuple[np.ndarray, np.ndarray]:
    """(env steps, eval return) of the results; an absent or non-numeric ``eval_return`` reads as NaN."""
    steps = [float(record[keys.ENV_STEPS]) for record in records]
    returns = [as_number(record.get(keys.EVAL_RETURN)) for record in records]
    return (
        np.asarray(steps, dtype=float),
        np.asarray([float("nan") if value is None else value for value in returns], dtype=float),
    )


def _read_run(directory: Path, planned: Mapping[str, dict[str, Any]]) -> TrialRun | None:
    """A trial directory's run; its TRIAL dict is the planned one its ``params.json`` axes name."""
    try:
        params = json.loads((directory / PARAMS_FILE).read_text(encoding="utf-8"))
        key = trial_key_of(params)
    except (OSError, ValueError, KeyError, TypeError):
        return None
    trial = planned.get(key) or {
        "trial_key": key,
        "algorithm": params["algorithm"],
        "environment": params["environment"],
        "seed": trial_seed(params),
    }
    if params.get("search"):  # each random-search sample is a row of its own
        trial = {**trial, "algorithm": algorithm_label(trial["algorithm"], params["search"])}
    records, malformed = read_results(directory / RESULT_FILE)
    steps, returns = _curve(records)
    return TrialRun(
        trial=trial,
        directory=directory,
        env_steps=steps,
        eval_return=returns,
        malformed_lines=malformed,
        records=tuple(records),
    )


def _restart_identity(trial: dict[str, Any]) -> tuple[str, str, str]:
    """What the directories of one trial and its restarts share: its key and labels."""
    return str(trial.get("trial_key")), algorithm_of(trial), environment_of(trial)


@dataclass
class _TrialDirectories:
    """Every readable trial directory below an experiment, with the restarts of a trial together."""

    by_trial: dict[tuple[str, str, str], list[TrialRun]] = field(default_factory=dict)
    ignored: list[Path] = field(default_factory=list)
    malformed_lines: int = 0


def _read_trial_directories(root: Path, planned: Mapping[str, dict[str, Any]]) -> _TrialDirectories:
    found = _TrialDirectories()
    for directory in sorted({path.parent for path in root.rglob(PARAMS_FILE)}):
        if directory == root:
            continue
        run = _read_run(directory, planned)
        if run is None:
            found.ignored.append(directory)
            continue
        found.malformed_lines += run.malformed_lines
        found.by_trial.setdefault(_restart_identity(run.trial), []).append(run)
    return found


def _furthest_restarts(by_trial: Mapping[Any, list[TrialRun]]) -> tuple[list[TrialRun], list[Path]]:
    """(one run per trial, the directories of the restarts left out)."""
    runs: list[TrialRun] = []
    duplicates: list[Path] = []
    for candidates in by_trial.values():
        # The restart that got furthest; then the one with more points; then the first path.
        ranked = sorted(
            candidates,
            key=lambda r: (-(r.last_env_steps if r.env_steps.size else -math.inf), -r.env_steps.size),
        )
        runs.append(ranked[0])
        duplicates.extend(r.directory for r in ranked[1:])
    return runs, duplicates


def load_experiment(experiment_dir: str | Path) -> Experiment:
    """Read ``experiment_spec.json`` and every trial directory below ``experiment_dir``."""
    root = Path(experiment_dir)
    spec_path = root / SPEC_FILE
    if not spec_path.is_file():
        raise FileNotFoundError(f"{spec_path} not found: is {root} an experiment directory written by the runner?")
    spec = json.loads(spec_path.read_text(encoding="utf-8"))
    planned = [trial for trial in spec.get("trials", []) if isinstance(trial, dict)]
    planned_keys = {str(trial.get("trial_key")) for trial in planned}
    found = _read_trial_directories(root, {str(trial.get("trial_key")): trial for trial in planned})
    runs, duplicates = _furthest_restarts(found.by_trial)
    run_keys = {run.trial_key for run in runs}
    return Experiment(
        directory=root,
        name=str(spec.get("name", root.name)),
        budget_env_steps=float(spec["budget_env_steps"]),
        auc_versus=spec.get("auc_versus") or None,
        planned=planned,
        eval_explore=spec.get("eval_explore"),
        eval_stop_at_return=spec.get("eval_stop_at_return"),
        runs=runs,
        missing=[trial for trial in planned if str(trial.get("trial_key")) not in run_keys],
        malformed_lines=found.malformed_lines,
        ignored_dirs=found.ignored,
        duplicate_dirs=duplicates,
        unplanned_runs=sum(run.trial_key not in planned_keys for run in runs),
    )
