"""Experiment files: a YAML grid of algorithms x environments x seeds (x hyperparameters), expanded into trials.

A file is read and checked whole before Ray starts: its schema (``schema.py``),
what depends on more than one section, every environment (built once with its
env_config, its spaces checked) and every trial's algorithm config
(``AlgorithmConfig.validate()``), so that a typo fails in a second with the
file, the key and what is allowed, not an hour into a cluster run. The schema
is documented in ``tune_configs/README.md``.
"""

from __future__ import annotations

import itertools
import logging
import math
from collections.abc import Iterable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import yaml

from soc_rllib.envs import check_env_config, check_env_name, check_spaces, make_env
from soc_rllib.experiments import schema
from soc_rllib.experiments.algorithm_registry import training_key_refusal
from soc_rllib.experiments.schema import SpecError
from soc_rllib.experiments.trial_config import build_algorithm_config
from soc_rllib.experiments.trials import Trial, algorithm_label, environment_label, trial_key

# Tried per space when a search is validated; beyond this, each key is checked alone.
MAX_CORNERS = 256
RLLIB_VALIDATION_ADVICE = "\nTo suppress all validation errors"
"""How RLlib's ``_value_error`` starts its advice to switch validation off, which no experiment file can do."""
SMOKE_DEFAULTS = {"budget_env_steps": 2000, "evaluation": {"interval_env_steps": 1000, "episodes": 2}}


@dataclass(frozen=True)
class Search:
    """A sampled search space (random on top of the grid, or Optuna's TPE), with an optional early-stopping scheduler."""

    num_samples: int
    space: dict[str, dict[str, Any]]
    algorithm: str = "random"
    objective: str = "eval_return"
    scheduler: str = "none"
    grace_period_env_steps: int | None = None
    reduction_factor: float = 2.0
    start_points: list[dict[str, Any]] = field(default_factory=list)
    """Points trained first (``search.start_points``), each a mapping of space keys to values."""


@dataclass(frozen=True)
class ExperimentSpec:
    """A checked experiment file: the trials and how to run and report them."""

    name: str
    source: str
    budget_env_steps: int
    eval_interval_env_steps: int
    eval_episodes: int
    trials: tuple[Trial, ...]
    eval_explore: bool = True
    eval_stop_at_return: float | None = None
    """``evaluation.stop_at_return``: a trial ends at its first evaluation whose mean return reaches it."""
    algorithm_labels: tuple[str, ...] = ()
    environment_labels: tuple[str, ...] = ()
    seeds: tuple[int, ...] = ()
    grid: dict[str, list[Any]] = field(default_factory=dict)
    search: Search | None = None
    resources: dict[str, int] = field(default_factory=dict)
    max_concurrent_trials: int | None = None
    checkpoint_every_evaluations: int = 1
    checkpoints_to_keep: int = 2
    checkpoint_replay_buffer: bool | None = None
    """``checkpoint.replay_buffer``: the off-policy algorithms' ``store_buffer_in_checkpoints``; None: theirs."""
    max_failures: int = 2
    auc_versus: str | None = None

    @property
    def num_trials(self) -> int:
        return len(self.trials) * (self.search.num_samples if self.search else 1)

    @property
    def total_env_steps(self) -> int:
        return self.num_trials * self.budget_env_steps

    def with_name(self, name: str) -> ExperimentSpec:
        schema.check_name(name, self.source)
        return replace(self, name=name)


def load_spec(path: str | Path, *, smoke: bool = False) -> ExperimentSpec:
    """Reads and checks an experiment file; ``smoke`` applies its ``smoke:`` section (or small defaults)."""
    path = Path(path)
    source = str(path)
    if not path.is_file():
        raise SpecError(f"{source}: no such experiment file")
    try:
        document = yaml.safe_load(path.read_text())
    except yaml.YAMLError as error:
        raise SpecError(f"{source}: not valid YAML: {error}") from error
    return parse_spec(document, source=source, smoke=smoke)


def parse_spec(document: Any, *, source: str = "<spec>", smoke: bool = False) -> ExperimentSpec:
    """Checks a parsed YAML document and expands it into trials (see ``tune_configs/README.md``)."""
    file = schema.validate_section(schema.ExperimentFile, document, source)
    if smoke:
        file = schema.validate_section(schema.ExperimentFile, _with_smoke(file), source)
    names = [algorithm.name for algorithm in file.algorithms]
    _check_training_keys(source, "training", file.training, names)
    _check_training_keys(source, "grid", file.grid, names)
    for index, algorithm in enumerate(file.algorithms):
        _check_training_keys(source, f"algorithms[{index}].training", algorithm.training, [algorithm.name])
    algorithm_labels = _unique(source, "algorithms", [a.label or a.name for a in file.algorithms])
    environments = [_environment(source, f"environments[{i}]", env) for i, env in enumerate(file.environments)]
    environment_labels = _unique(
        source, "environments", [env.label or environment_label(env.name, env.env_config) for env in environments]
    )
    budget = file.budget_env_steps
    search = _search(source, file, names)
    auc_versus = file.report.auc_versus
    if auc_versus is not None and not any(auc_versus in env.env_config for env in environments):
        raise SpecError(f"{source}: report.auc_versus: {auc_versus!r} is not an env_config key of any environment")
    resources = file.resources.model_dump(exclude_none=True)
    max_concurrent = resources.pop("max_concurrent_trials", None)
    spec = ExperimentSpec(
        name=file.name,
        source=source,
        budget_env_steps=budget,
        eval_interval_env_steps=file.evaluation.interval_env_steps or max(1, budget // 10),
        eval_episodes=file.evaluation.episodes,
        eval_explore=file.evaluation.explore,
        eval_stop_at_return=file.evaluation.stop_at_return,
        trials=tuple(
            _expand(
                file.algorithms,
                algorithm_labels,
                environments,
                environment_labels,
                file.seeds,
                file.training,
                file.grid,
            )
        ),
        algorithm_labels=tuple(algorithm_labels),
        environment_labels=tuple(environment_labels),
        seeds=tuple(file.seeds),
        grid=dict(file.grid),
        search=search,
        resources=resources,
        max_concurrent_trials=max_concurrent,
        checkpoint_every_evaluations=file.checkpoint.every_evaluations,
        checkpoints_to_keep=file.checkpoint.num_to_keep,
        checkpoint_replay_buffer=file.checkpoint.replay_buffer,
        max_failures=file.max_failures,
        auc_versus=auc_versus,
    )
    _validate_configs(spec)
    return spec


def _with_smoke(file: schema.ExperimentFile) -> dict[str, Any]:
    """A few-minute version of a file: its ``smoke:`` overrides, or one seed and a tiny budget."""
    document = file.model_dump(exclude_none=True, exclude={"smoke"})
    smoke = file.smoke.model_dump(exclude_none=True) if file.smoke else {}
    merged = {**document, **SMOKE_DEFAULTS, "seeds": file.seeds[:1], **smoke}
    if file.search is not None and "search" not in smoke:
        # One sample; a scheduler's grace period falls back to one evaluation interval.
        search = merged["search"]
        search["num_samples"] = 1
        search["scheduler"].pop("grace_period_env_steps", None)
    return merged


def _check_training_keys(source: str, where: str, settings: Iterable[str], algorithm_names: list[str]) -> None:
    for key in settings:
        refusal = training_key_refusal(key, algorithm_names)
        if refusal:
            raise SpecError(f"{source}: {where}.{key}: {refusal}")


def _unique(source: str, where: str, labels: list[str]) -> list[str]:
    for index, label in enumerate(labels):
        if label in labels[:index]:
            raise SpecError(f"{source}: {where}: {label!r} appears twice; give each entry a distinct label")
    return labels


def _environment(source: str, where: str, entry: schema.Environment) -> schema.Environment:
    """The entry with its env_config checked: the env is built once as a trial would build it, its spaces checked."""
    try:
        check_env_name(entry.name, entry.modules)
        env_config = check_env_config(entry.name, entry.env_config)
    except ValueError as error:
        raise SpecError(f"{source}: {where}: {error}") from error
    try:
        env = make_env(entry.name, env_config, entry.modules)
    except (ValueError, TypeError) as error:
        raise SpecError(f"{source}: {where}.env_config: {entry.name} refuses it: {error}") from error
    try:
        check_spaces(env, entry.name)
        spaces = (env.observation_space, env.action_space)
    except ValueError as error:
        raise SpecError(f"{source}: {where}: {error}") from error
    finally:
        env.close()
    for number, change in enumerate(entry.schedule):
        _check_task_change(source, f"{where}.schedule[{number}].env_config", entry, env_config, change, spaces)
    return entry.model_copy(update={"env_config": env_config})


def _check_task_change(source: str, where: str, entry, env_config: dict, change, spaces: tuple) -> None:
    """The env takes the change's env_config (merged onto the entry's) and keeps its spaces: the networks stay."""
    try:
        changed = check_env_config(entry.name, {**env_config, **change.env_config})
        env = make_env(entry.name, changed, entry.modules)
    except (ValueError, TypeError) as error:
        raise SpecError(f"{source}: {where}: {entry.name} refuses it: {error}") from error
    try:
        if (env.observation_space, env.action_space) != spaces:
            raise SpecError(
                f"{source}: {where}: the change gives {entry.name} other spaces ({env.observation_space}, "
                f"{env.action_space}); a change of task must keep the networks' spaces"
            )
    finally:
        env.close()


def task_schedule(environment: schema.Environment) -> list[dict[str, Any]]:
    """The environment entry's changes of task as trials keep them, each with its whole env_config."""
    return [
        {"after_episodes": change.after_episodes, "env_config": {**environment.env_config, **change.env_config}}
        for change in environment.schedule
    ]


def _search(source: str, file: schema.ExperimentFile, algorithm_names: list[str]) -> Search | None:
    search, budget = file.search, file.budget_env_steps
    if search is None:
        return None
    _check_training_keys(source, "search.space", search.space, algorithm_names)
    grace = search.scheduler.grace_period_env_steps
    if grace is not None and grace > budget:
        raise SpecError(f"{source}: search.scheduler.grace_period_env_steps: {grace} exceeds budget_env_steps={budget}")
    if search.algorithm == "optuna":
        _check_optuna(source, file)
    return Search(
        num_samples=search.num_samples,
        space={key: {dist.kind: dist.values} for key, dist in search.space.items()},
        algorithm=search.algorithm,
        objective=search.objective,
        scheduler=search.scheduler.type,
        grace_period_env_steps=grace,
        reduction_factor=search.scheduler.reduction_factor,
        start_points=[dict(point) for point in search.start_points],
    )


def _check_optuna(source: str, file: schema.ExperimentFile) -> None:
    """TPE models one objective over one space: one algorithm, one environment, every axis in the space."""
    where = f"{source}: search.algorithm: optuna"
    if len(file.algorithms) > 1 or len(file.environments) > 1:
        raise SpecError(
            f"{where} searches one algorithm on one environment (got {len(file.algorithms)} algorithms, "
            f"{len(file.environments)} environments); write one file per pair, so that each search is compared alike"
        )
    if file.grid:
        keys = ", ".join(file.grid)
        raise SpecError(f"{where} samples every setting: move the grid keys ({keys}) into search.space as choices")
    try:
        import optuna  # noqa: F401
    except ImportError:
        raise SpecError(f"{where} needs the optuna package: pip install 'soc-rllib[search]'") from None


def _expand(algorithms, algorithm_labels, environments, environment_labels, seeds, common, grid) -> list[Trial]:
    keys = list(grid)
    points = [dict(zip(keys, values, strict=True)) for values in itertools.product(*(grid[key] for key in keys))]
    trials = []
    rows = zip(algorithms, algorithm_labels, strict=True)
    columns = list(zip(environments, environment_labels, strict=True))
    for (algorithm, base), (environment, column), point, seed in itertools.product(rows, columns, points, seeds):
        label = algorithm_label(base, point)
        trials.append(
            Trial(
                trial_key=trial_key(label, column, seed),
                algorithm=label,
                algorithm_name=algorithm.name,
                environment=column,
                env=environment.name,
                env_config=dict(environment.env_config),
                env_modules=list(environment.modules),
                preset=environment.preset,
                seed=seed,
                hyperparameters=point,
                training={**common, **algorithm.training, **point},
                env_schedule=task_schedule(environment),
            )
        )
    return trials


def _validate_configs(spec: ExperimentSpec) -> None:
    """Builds and validates every trial's RLlib config (and the corners of a search space)."""
    # validate() logs a "new API stack" notice per config: hundreds for a table, none useful here.
    notices = logging.getLogger("ray.rllib.algorithms.algorithm_config")
    level = notices.level
    notices.setLevel(logging.ERROR)
    try:
        for trial in spec.trials:
            for sampled in _search_corners(spec.search):
                _validate_one(spec, trial, sampled)
    finally:
        notices.setLevel(level)


def _validate_one(spec: ExperimentSpec, trial: Trial, sampled: dict[str, Any]) -> None:
    try:
        build_algorithm_config(
            trial,
            resources=spec.resources,
            eval_episodes=spec.eval_episodes,
            eval_explore=spec.eval_explore,
            sampled=sampled,
            checkpoint_replay_buffer=spec.checkpoint_replay_buffer,
        ).validate()
    except (ValueError, TypeError) as error:
        where = f"algorithm {trial.algorithm!r} on environment {trial.environment!r}"
        if sampled:
            where += f" with search values {sampled}"
        refusal = str(error).partition(RLLIB_VALIDATION_ADVICE)[0]
        raise SpecError(f"{spec.source}: {where}: {refusal}") from error


def _search_corners(search: Search | None) -> list[dict[str, Any]]:
    """Every choice and both bounds of each range, and the start points: the settings most likely to break a config."""
    if search is None:
        return [{}]
    values = {key: next(iter(dist.values())) for key, dist in search.space.items()}
    if math.prod(len(options) for options in values.values()) <= MAX_CORNERS:
        keys = list(values)
        corners = [dict(zip(keys, combo, strict=True)) for combo in itertools.product(*values.values())]
    else:
        corners = [{key: option} for key, options in values.items() for option in options]
    return corners + search.start_points
