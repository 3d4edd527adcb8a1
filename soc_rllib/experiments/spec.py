"""Experiment files: a YAML grid of algorithms x environments x seeds (x hyperparameters).

A file is read and checked whole before Ray starts: every key, every type and
every trial's algorithm config (``AlgorithmConfig.validate()``), so that a typo
fails in a second with the file, the key and what is allowed, not an hour into
a cluster run. The schema is documented in ``tune_configs/README.md``.
"""

from __future__ import annotations

import inspect
import itertools
import json
import logging
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import yaml

from soc_rllib.algorithms.a2c.a2c import A2CConfig
from soc_rllib.algorithms.oc.oc import OCConfig
from soc_rllib.algorithms.ppo_lstm.ppo_lstm import PPOLSTMConfig, PPOLSTMMiniGridConfig
from soc_rllib.algorithms.presets import PRESETS
from soc_rllib.algorithms.sac_recurrent.sac_recurrent import SACRecurrentConfig
from soc_rllib.algorithms.soc.soc import SOCConfig
from soc_rllib.envs import check_env_config, check_env_name, make_env

# Algorithm names of experiment files: a config class and the settings that make the row.
ALGORITHMS: Mapping[str, tuple[type, dict[str, Any]]] = {
    "SOC": (SOCConfig, {}),
    "OC": (OCConfig, {}),
    "A2C": (A2CConfig, {"core": "lstm"}),
    "A2C-RIM": (A2CConfig, {"core": "rim"}),
    "SAC": (SACRecurrentConfig, {}),
    "PPO": (PPOLSTMConfig, {}),
    "PPO-MiniGrid": (PPOLSTMMiniGridConfig, {}),
}
DISTRIBUTIONS = ("choice", "uniform", "loguniform", "randint")
SCHEDULERS = ("asha", "none")
RESOURCE_KEYS = ("num_env_runners", "num_envs_per_env_runner")
NAME_PATTERN = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")
# Tried per space when a search is validated; beyond this, each key is checked alone.
MAX_CORNERS = 256
RLLIB_VALIDATION_ADVICE = "\nTo suppress all validation errors"
"""How RLlib's ``_value_error`` starts its advice to switch validation off, which no experiment file can do."""


class SpecError(ValueError):
    """An experiment file that cannot run, naming the file, the key and what is allowed."""


@dataclass(frozen=True)
class Trial:
    """One grid point: what a Tune trial trains, and the labels its report row and column get."""

    trial_key: str
    algorithm: str
    algorithm_name: str
    environment: str
    env: str
    env_config: dict[str, Any]
    preset: str | None
    seed: int
    hyperparameters: dict[str, Any]
    training: dict[str, Any]

    def to_dict(self) -> dict[str, Any]:
        return {name: getattr(self, name) for name in self.__dataclass_fields__}

    @classmethod
    def from_dict(cls, values: Mapping[str, Any]) -> Trial:
        return cls(**{name: values[name] for name in cls.__dataclass_fields__})


@dataclass(frozen=True)
class Search:
    """A sampled search space on top of the grid, with an optional early-stopping scheduler."""

    num_samples: int
    space: dict[str, dict[str, Any]]
    scheduler: str = "none"
    grace_period_env_steps: int | None = None
    reduction_factor: float = 2.0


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
        _check_name(self.source, "name", name)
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
    document = _mapping(source, "the file", document)
    _check_keys(
        source,
        "the file",
        document,
        TOP_LEVEL_KEYS,
        required=("name", "algorithms", "environments", "seeds", "budget_env_steps"),
    )
    if smoke:
        document = _apply_smoke(source, document)
    name = _check_name(source, "name", document["name"])
    budget = _positive_int(source, "budget_env_steps", document["budget_env_steps"])
    interval, episodes, explore, stop_at_return = _evaluation(source, document.get("evaluation", {}), budget)
    seeds = _seeds(source, document["seeds"])
    algorithms = _algorithms(source, document["algorithms"])
    environments = _environments(source, document["environments"])
    algorithm_names = [entry["name"] for entry in algorithms]
    common = _training(source, "training", document.get("training", {}), algorithm_names)
    grid = _grid(source, document.get("grid", {}), algorithm_names)
    search = _search(source, document.get("search"), algorithm_names, budget)
    resources, max_concurrent = _resources(source, document.get("resources", {}))
    checkpoint, replay_buffer = _checkpoint(source, document.get("checkpoint", {}))
    auc_versus = _auc_versus(source, document.get("report", {}), environments)

    spec = ExperimentSpec(
        name=name,
        source=source,
        budget_env_steps=budget,
        eval_interval_env_steps=interval,
        eval_episodes=episodes,
        eval_explore=explore,
        eval_stop_at_return=stop_at_return,
        trials=tuple(_expand(algorithms, environments, seeds, common, grid)),
        algorithm_labels=tuple(entry["label"] for entry in algorithms),
        environment_labels=tuple(entry["label"] for entry in environments),
        seeds=tuple(seeds),
        grid=grid,
        search=search,
        resources=resources,
        max_concurrent_trials=max_concurrent,
        checkpoint_every_evaluations=_positive_int(
            source, "checkpoint.every_evaluations", checkpoint.get("every_evaluations", 1)
        ),
        checkpoints_to_keep=_positive_int(source, "checkpoint.num_to_keep", checkpoint.get("num_to_keep", 2)),
        checkpoint_replay_buffer=replay_buffer,
        max_failures=_non_negative_int(source, "max_failures", document.get("max_failures", 2)),
        auc_versus=auc_versus,
    )
    _validate_configs(spec)
    return spec


def _evaluation(source: str, evaluation: Any, budget: int) -> tuple[int, int, bool, float | None]:
    """(interval in env steps, episodes, explore, stop_at_return) of the ``evaluation`` section."""
    evaluation = _mapping(source, "evaluation", evaluation)
    _check_keys(source, "evaluation", evaluation, ("interval_env_steps", "episodes", "explore", "stop_at_return"))
    interval = _positive_int(
        source, "evaluation.interval_env_steps", evaluation.get("interval_env_steps", max(1, budget // 10))
    )
    episodes = _positive_int(source, "evaluation.episodes", evaluation.get("episodes", 10))
    explore = evaluation.get("explore", True)
    if not isinstance(explore, bool):
        raise SpecError(f"{source}: evaluation.explore: must be true (sample as in training) or false (greedy)")
    stop_at_return = evaluation.get("stop_at_return")
    if stop_at_return is not None:
        if not _is_number(stop_at_return) or not math.isfinite(stop_at_return):
            raise SpecError(
                f"{source}: evaluation.stop_at_return: must be a finite number (the mean evaluation return at "
                f"which a trial ends), got {stop_at_return!r}"
            )
        stop_at_return = float(stop_at_return)
    return interval, episodes, explore, stop_at_return


def _resources(source: str, resources: Any) -> tuple[dict[str, int], int | None]:
    """(the EnvRunner settings, max_concurrent_trials) of the ``resources`` section."""
    resources = _mapping(source, "resources", resources)
    _check_keys(source, "resources", resources, (*RESOURCE_KEYS, "max_concurrent_trials"))
    max_concurrent = resources.pop("max_concurrent_trials", None)
    if max_concurrent is not None:
        _positive_int(source, "resources.max_concurrent_trials", max_concurrent)
    if "num_env_runners" in resources:
        _non_negative_int(source, "resources.num_env_runners", resources["num_env_runners"])
    if "num_envs_per_env_runner" in resources:
        _positive_int(source, "resources.num_envs_per_env_runner", resources["num_envs_per_env_runner"])
    return resources, max_concurrent


def _checkpoint(source: str, checkpoint: Any) -> tuple[dict[str, Any], bool | None]:
    """(the ``checkpoint`` section, its ``replay_buffer`` flag); the counts are checked where the spec takes them."""
    checkpoint = _mapping(source, "checkpoint", checkpoint)
    _check_keys(source, "checkpoint", checkpoint, ("every_evaluations", "num_to_keep", "replay_buffer"))
    replay_buffer = checkpoint.get("replay_buffer")
    if replay_buffer is not None and not isinstance(replay_buffer, bool):
        raise SpecError(
            f"{source}: checkpoint.replay_buffer: must be true (checkpoints hold the off-policy algorithms' replay "
            f"buffers) or false (networks and optimisers only), got {replay_buffer!r}"
        )
    return checkpoint, replay_buffer


def _auc_versus(source: str, report: Any, environments: list[dict[str, Any]]) -> str | None:
    """``report.auc_versus``: an env_config key of at least one environment, or None."""
    report = _mapping(source, "report", report)
    _check_keys(source, "report", report, ("auc_versus",))
    auc_versus = report.get("auc_versus")
    if auc_versus is not None and not any(auc_versus in env["env_config"] for env in environments):
        raise SpecError(f"{source}: report.auc_versus: {auc_versus!r} is not an env_config key of any environment")
    return auc_versus


def build_algorithm_config(
    trial: Trial,
    *,
    resources: Mapping[str, int],
    eval_episodes: int,
    eval_explore: bool = True,
    sampled: Mapping[str, Any] | None = None,
    checkpoint_replay_buffer: bool | None = None,
):
    """The RLlib config of one trial: preset, environment, overrides, resources, seed, evaluation, checkpoints."""
    config_class, fixed = ALGORITHMS[trial.algorithm_name]
    config = config_class.from_preset(trial.preset) if trial.preset else config_class()
    config.environment(trial.env, env_config=dict(trial.env_config))
    config.training(**{**fixed, **trial.training, **(sampled or {})})
    if checkpoint_replay_buffer is not None and isinstance(config, SOCConfig):  # on-policy ones keep no buffer
        config.training(store_buffer_in_checkpoints=checkpoint_replay_buffer)
    if resources:
        config.env_runners(**resources)
    config.debugging(seed=trial.seed)
    # A crashed EnvRunner is replaced; a crashed trial is retried by Tune from its checkpoint.
    config.fault_tolerance(restart_failed_env_runners=True)
    # The runner calls evaluate() itself every eval_interval_env_steps; a non-zero
    # interval is what makes RLlib build the (local) evaluation EnvRunner.
    config.evaluation(
        evaluation_interval=EVALUATE_ONLY_WHEN_ASKED,
        evaluation_duration=eval_episodes,
        evaluation_duration_unit="episodes",
        evaluation_num_env_runners=0,
        # explore=True samples actions (and SOC's options and beta) as in training; False acts greedily.
        evaluation_config={"explore": eval_explore},
    )
    return config


EVALUATE_ONLY_WHEN_ASKED = 10**9


def evaluation_mode(explore: bool | None) -> str:
    """How the evaluation episodes acted: ``evaluation.explore`` of the experiment file."""
    if explore is None:
        return "mode not recorded (an experiment written before evaluation.explore existed: sampled)"
    return "sampled actions, options and terminations, as in training" if explore else "greedy (explore=False)"


TOP_LEVEL_KEYS = (
    "name",
    "description",
    "algorithms",
    "environments",
    "seeds",
    "budget_env_steps",
    "evaluation",
    "training",
    "grid",
    "search",
    "resources",
    "checkpoint",
    "max_failures",
    "report",
    "smoke",
)
SMOKE_DEFAULTS = {"budget_env_steps": 2000, "evaluation": {"interval_env_steps": 1000, "episodes": 2}}


def _apply_smoke(source: str, document: dict[str, Any]) -> dict[str, Any]:
    """A few-minute version of a file: its ``smoke:`` overrides, or one seed and a tiny budget."""
    smoke = _mapping(source, "smoke", document.get("smoke", {}))
    _check_keys(source, "smoke", smoke, ("seeds", "budget_env_steps", "evaluation", "search"))
    seeds = _seeds(source, document["seeds"])
    overrides = {**SMOKE_DEFAULTS, "seeds": seeds[:1], **smoke}
    merged = {**document, **overrides}
    search = document.get("search")
    if isinstance(search, Mapping) and "search" not in smoke:
        # One sample; a scheduler's grace period falls back to one evaluation interval.
        merged["search"] = {**search, "num_samples": 1}
        if isinstance(search.get("scheduler"), Mapping):
            scheduler = {key: value for key, value in search["scheduler"].items() if key != "grace_period_env_steps"}
            merged["search"]["scheduler"] = scheduler
    return merged


def _expand(algorithms, environments, seeds, common, grid) -> list[Trial]:
    keys = list(grid)
    points = [dict(zip(keys, values, strict=True)) for values in itertools.product(*(grid[key] for key in keys))]
    trials = []
    for algorithm, environment, point, seed in itertools.product(algorithms, environments, points, seeds):
        label = algorithm_label(algorithm["label"], point)
        trials.append(
            Trial(
                trial_key=trial_key(label, environment["label"], seed),
                algorithm=label,
                algorithm_name=algorithm["name"],
                environment=environment["label"],
                env=environment["name"],
                env_config=dict(environment["env_config"]),
                preset=environment["preset"],
                seed=seed,
                hyperparameters=point,
                training={**common, **algorithm["training"], **point},
            )
        )
    return trials


def algorithm_label(base: str, point: Mapping[str, Any]) -> str:
    """A report row: the algorithm's label and its grid point, e.g. ``SOC num_options=2``."""
    return " ".join([base, *(f"{key}={_short(value)}" for key, value in point.items())])


def trial_key(algorithm: str, environment: str, seed: int) -> str:
    return f"{algorithm} | {environment} | seed={seed}"


def trial_key_of(config: Mapping[str, Any]) -> str:
    """The planned trial a Tune trial's config (its ``params.json``) points at: its grid axes name it."""
    point = {key: config[key] for key in config["run"]["grid_keys"]}
    return trial_key(algorithm_label(config["algorithm"], point), config["environment"], config["seed"])


def _validate_configs(spec: ExperimentSpec) -> None:
    """Builds and validates every trial's RLlib config (and the corners of a search space)."""
    # validate() logs a "new API stack" notice per config: hundreds for a table, none useful here.
    notices = logging.getLogger("ray.rllib.algorithms.algorithm_config")
    level = notices.level
    notices.setLevel(logging.ERROR)
    try:
        _validate_each(spec)
    finally:
        notices.setLevel(level)


def _validate_each(spec: ExperimentSpec) -> None:
    for trial in spec.trials:
        for sampled in _search_corners(spec.search):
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
    """Every choice and both bounds of each range: the settings most likely to break a config."""
    if search is None:
        return [{}]
    values = {
        key: (dist["choice"] if "choice" in dist else list(next(iter(dist.values()))))
        for key, dist in search.space.items()
    }
    if math.prod(len(options) for options in values.values()) <= MAX_CORNERS:
        keys = list(values)
        return [dict(zip(keys, combo, strict=True)) for combo in itertools.product(*values.values())]
    return [{key: option} for key, options in values.items() for option in options]


def _entries(source: str, key: str, entries: Any, allowed: tuple[str, ...]):
    """(where, mapping) per entry of a list whose items are NAME or a mapping with a name."""
    for index, entry in enumerate(_non_empty_list(source, key, entries)):
        where = f"{key}[{index}]"
        entry = _mapping(source, where, {"name": entry} if isinstance(entry, str) else entry)
        _check_keys(source, where, entry, allowed, required=("name",))
        yield where, entry


def _algorithms(source: str, entries: Any) -> list[dict[str, Any]]:
    parsed = []
    for where, entry in _entries(source, "algorithms", entries, ("name", "label", "training")):
        name = entry["name"]
        if name not in ALGORITHMS:
            raise SpecError(f"{source}: {where}.name: unknown algorithm {name!r}; allowed: {', '.join(ALGORITHMS)}")
        label = _label(source, f"{where}.label", entry.get("label", name))
        training = _training(source, f"{where}.training", entry.get("training", {}), [name])
        parsed.append({"name": name, "label": label, "training": training})
    _unique(source, "algorithms", [entry["label"] for entry in parsed])
    return parsed


def _environments(source: str, entries: Any) -> list[dict[str, Any]]:
    parsed = []
    built: set[str] = set()
    for where, entry in _entries(source, "environments", entries, ("name", "label", "preset", "env_config")):
        name = entry["name"]
        try:
            check_env_name(name)
            env_config = check_env_config(name, _mapping(source, f"{where}.env_config", entry.get("env_config", {})))
        except (ValueError, TypeError) as error:
            raise SpecError(f"{source}: {where}: {error}") from error
        _build_env_once(source, f"{where}.env_config", name, env_config, built)
        preset = entry.get("preset")
        if preset is not None and preset not in PRESETS:
            raise SpecError(f"{source}: {where}.preset: unknown preset {preset!r}; allowed: {', '.join(PRESETS)}")
        default_label = " ".join([name, *(f"{key}={_short(value)}" for key, value in env_config.items())])
        label = _label(source, f"{where}.label", entry.get("label", default_label))
        parsed.append({"name": name, "label": label, "preset": preset, "env_config": env_config})
    _unique(source, "environments", [entry["label"] for entry in parsed])
    return parsed


def _build_env_once(source: str, where: str, name: str, env_config: dict[str, Any], built: set[str]) -> None:
    """Builds the environment as a trial would, so that its own checks of ``env_config`` run before Ray starts."""
    key = json.dumps([name, env_config], sort_keys=True, default=repr)
    if key in built:
        return
    try:
        make_env(name, env_config).close()
    except (ValueError, TypeError) as error:
        raise SpecError(f"{source}: {where}: {name} refuses it: {error}") from error
    built.add(key)


def _training(source: str, where: str, overrides: Any, algorithm_names: list[str]) -> dict[str, Any]:
    overrides = _mapping(source, where, overrides)
    for key in overrides:
        _check_training_key(source, f"{where}.{key}", key, algorithm_names)
    return dict(overrides)


def _grid(source: str, grid: Any, algorithm_names: list[str]) -> dict[str, list[Any]]:
    grid = _mapping(source, "grid", grid)
    for key, values in grid.items():
        _check_training_key(source, f"grid.{key}", key, algorithm_names)
        _non_empty_list(source, f"grid.{key}", values)
    return {key: list(values) for key, values in grid.items()}


def _search(source: str, search: Any, algorithm_names: list[str], budget: int) -> Search | None:
    if search is None:
        return None
    search = _mapping(source, "search", search)
    _check_keys(source, "search", search, ("num_samples", "space", "scheduler"), required=("space",))
    space = _mapping(source, "search.space", search["space"])
    if not space:
        raise SpecError(
            f"{source}: search.space: empty; give at least one key with a distribution ({', '.join(DISTRIBUTIONS)})"
        )
    for key, dist in space.items():
        where = f"search.space.{key}"
        _check_training_key(source, where, key, algorithm_names)
        dist = _mapping(source, where, dist)
        if len(dist) != 1 or next(iter(dist)) not in DISTRIBUTIONS:
            raise SpecError(f"{source}: {where}: give exactly one distribution; allowed: {', '.join(DISTRIBUTIONS)}")
        kind, args = next(iter(dist.items()))
        args = _non_empty_list(source, f"{where}.{kind}", args)
        if kind != "choice" and (len(args) != 2 or not all(_is_number(arg) for arg in args) or not args[0] < args[1]):
            raise SpecError(f"{source}: {where}.{kind}: needs [low, high] numbers with low < high, got {args!r}")
        if kind == "loguniform" and args[0] <= 0:
            raise SpecError(f"{source}: {where}.loguniform: bounds must be > 0, got {args!r}")
        if kind == "randint" and not all(isinstance(arg, int) for arg in args):
            raise SpecError(f"{source}: {where}.randint: bounds must be integers, got {args!r}")
    scheduler = _mapping(source, "search.scheduler", search.get("scheduler", {"type": "none"}))
    _check_keys(
        source,
        "search.scheduler",
        scheduler,
        ("type", "grace_period_env_steps", "reduction_factor"),
        required=("type",),
    )
    kind = scheduler["type"]
    if kind not in SCHEDULERS:
        raise SpecError(
            f"{source}: search.scheduler.type: unknown scheduler {kind!r}; allowed: {', '.join(SCHEDULERS)}"
        )
    grace = scheduler.get("grace_period_env_steps")
    if grace is not None and _positive_int(source, "search.scheduler.grace_period_env_steps", grace) > budget:
        raise SpecError(f"{source}: search.scheduler.grace_period_env_steps: {grace} exceeds budget_env_steps={budget}")
    reduction = scheduler.get("reduction_factor", 2.0)
    if not _is_number(reduction) or reduction <= 1:
        raise SpecError(f"{source}: search.scheduler.reduction_factor: must be a number > 1, got {reduction!r}")
    return Search(
        num_samples=_positive_int(source, "search.num_samples", search.get("num_samples", 1)),
        space={key: dict(dist) for key, dist in space.items()},
        scheduler=kind,
        grace_period_env_steps=grace,
        reduction_factor=float(reduction),
    )


def _check_training_key(source: str, where: str, key: str, algorithm_names: list[str]) -> None:
    for name in algorithm_names:
        allowed = training_keys(name)
        if key not in allowed:
            raise SpecError(
                f"{source}: {where}: {name} has no training setting {key!r}; allowed: {', '.join(sorted(allowed))}"
            )


def training_keys(algorithm_name: str) -> set[str]:
    """The keyword arguments of the algorithm config's ``training()`` (its own and RLlib's)."""
    config_class, fixed = ALGORITHMS[algorithm_name]
    keys = set()
    for klass in config_class.__mro__:
        method = klass.__dict__.get("training")
        if method is not None:
            keys |= {
                name
                for name, parameter in inspect.signature(method).parameters.items()
                if parameter.kind is inspect.Parameter.KEYWORD_ONLY
            }
    return keys - set(fixed)


def _seeds(source: str, seeds: Any) -> list[int]:
    if isinstance(seeds, int) and not isinstance(seeds, bool):
        return list(range(_positive_int(source, "seeds", seeds)))
    seeds = _non_empty_list(source, "seeds", seeds)
    for index, seed in enumerate(seeds):
        _non_negative_int(source, f"seeds[{index}]", seed)
    _unique(source, "seeds", seeds)
    return list(seeds)


def _check_name(source: str, where: str, name: Any) -> str:
    if not isinstance(name, str) or not NAME_PATTERN.match(name):
        raise SpecError(
            f"{source}: {where}: must be a directory-safe name (letters, digits, '_', '.', '-'), got {name!r}"
        )
    return name


def _label(source: str, where: str, label: Any) -> str:
    if not isinstance(label, str) or not label.strip():
        raise SpecError(f"{source}: {where}: must be a non-empty string, got {label!r}")
    return label


def _check_keys(source: str, where: str, mapping: Mapping, allowed, required=()) -> None:
    for key in mapping:
        if key not in allowed:
            raise SpecError(f"{source}: {where}: unknown key {key!r}; allowed: {', '.join(allowed)}")
    for key in required:
        if key not in mapping:
            raise SpecError(f"{source}: {where}: missing required key {key!r}")


def _mapping(source: str, where: str, value: Any) -> dict[str, Any]:
    if value is None:
        return {}
    if not isinstance(value, Mapping):
        raise SpecError(f"{source}: {where}: must be a mapping, got {type(value).__name__} {value!r}")
    return dict(value)


def _non_empty_list(source: str, where: str, value: Any) -> list[Any]:
    if not isinstance(value, list) or not value:
        raise SpecError(f"{source}: {where}: must be a non-empty list, got {value!r}")
    return value


def _unique(source: str, where: str, values: list[Any]) -> None:
    seen = set()
    for value in values:
        if value in seen:
            raise SpecError(f"{source}: {where}: {value!r} appears twice; give each entry a distinct label")
        seen.add(value)


def _positive_int(source: str, where: str, value: Any) -> int:
    return _int_at_least(source, where, value, 1)


def _non_negative_int(source: str, where: str, value: Any) -> int:
    return _int_at_least(source, where, value, 0)


def _int_at_least(source: str, where: str, value: Any, low: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < low:
        raise SpecError(f"{source}: {where}: must be an integer >= {low}, got {value!r}")
    return value


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _short(value: Any) -> str:
    """A compact label for a hyperparameter value: 0.0005 -> 5e-04, [a, b] -> a+b."""
    if isinstance(value, float):
        return f"{value:.3g}"
    if isinstance(value, (list, tuple)):
        return "+".join(_short(item) for item in value) or "none"
    return str(value)
