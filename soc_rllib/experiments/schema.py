"""The experiment file's schema, declared: one pydantic model per section, each key with its type and default.

Every section refuses keys it does not declare and names the ones it does;
every value error reads ``FILE: KEY.PATH: what is wrong, got VALUE``. Checks
that need more than one section (training keys against the file's algorithms,
labels that must differ, the ASHA grace period against the budget) or the
environments built live in ``spec.py``. ``json_schema()`` is the same schema
for editors (``soc-rllib schema``).
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from typing import Annotated, Any, ClassVar, NoReturn

from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, ValidationError, field_validator, model_validator
from pydantic_core import PydanticCustomError

from soc_rllib.algorithms.presets import PRESETS
from soc_rllib.experiments.algorithm_registry import ALGORITHMS

NAME_PATTERN = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")
DISTRIBUTIONS = ("choice", "uniform", "loguniform", "randint")
SEARCH_ALGORITHMS = ("random", "optuna")
OBJECTIVES = ("eval_return", "auc_to_date")
"""What a search maximises, as each trial reports it: the last evaluation's return, or the normalised AUC so far."""


class SpecError(ValueError):
    """An experiment file that cannot run, naming the file, the key and what is allowed."""


def fail(message: str) -> NoReturn:
    """Refuses a value; pydantic puts the key path in front of ``message``."""
    raise PydanticCustomError("experiment_file", "{message}", {"message": message})


def _int_at_least(low: int):
    def check(value: Any) -> int:
        if isinstance(value, bool) or not isinstance(value, int) or value < low:
            fail(f"must be an integer >= {low}, got {value!r}")
        return value

    return check


def _non_empty_list(value: Any) -> list[Any]:
    if not isinstance(value, list) or not value:
        fail(f"must be a non-empty list, got {value!r}")
    return value


def _list(value: Any) -> list[Any]:
    if not isinstance(value, list):
        fail(f"must be a list, got {value!r}")
    return value


def _mapping(value: Any) -> dict[str, Any]:
    if value is None:
        return {}
    if not isinstance(value, Mapping):
        fail(f"must be a mapping, got {type(value).__name__} {value!r}")
    return dict(value)


def _flag(meaning_true: str, meaning_false: str):
    def check(value: Any) -> bool:
        if not isinstance(value, bool):
            fail(f"must be true ({meaning_true}) or false ({meaning_false}), got {value!r}")
        return value

    return check


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _finite_number(value: Any) -> float:
    if not _is_number(value) or not math.isfinite(value):
        fail(f"must be a finite number, got {value!r}")
    return float(value)


def _directory_safe(value: Any) -> str:
    if not isinstance(value, str) or not NAME_PATTERN.match(value):
        fail(f"must be a directory-safe name (letters, digits, '_', '.', '-'), got {value!r}")
    return value


def _label(value: Any) -> str:
    if not isinstance(value, str) or not value.strip():
        fail(f"must be a non-empty string, got {value!r}")
    return value


def one_of(kind: str, allowed: list[str]):
    """A string among ``allowed`` (an enum in the JSON Schema), refused as an unknown ``kind`` otherwise."""

    def check(value: Any) -> str:
        if value not in allowed:
            fail(f"unknown {kind} {value!r}; allowed: {', '.join(allowed)}")
        return value

    return Annotated[str, Field(json_schema_extra={"enum": allowed}), BeforeValidator(check)]


def _seeds(value: Any) -> list[int]:
    if isinstance(value, int) and not isinstance(value, bool):
        return list(range(_int_at_least(1)(value)))
    seeds = [_int_at_least(0)(seed) for seed in _non_empty_list(value)]
    if len(set(seeds)) < len(seeds):
        fail(f"{next(s for s in seeds if seeds.count(s) > 1)!r} appears twice; give each seed once")
    return seeds


def _named(value: Any) -> Any:
    """``NAME`` is short for ``{name: NAME}``."""
    return {"name": value} if isinstance(value, str) else value


PositiveInt = Annotated[int, Field(ge=1), BeforeValidator(_int_at_least(1))]
NonNegativeInt = Annotated[int, Field(ge=0), BeforeValidator(_int_at_least(0))]
FiniteNumber = Annotated[float, BeforeValidator(_finite_number)]
Label = Annotated[str, Field(min_length=1), BeforeValidator(_label)]
Settings = Annotated[dict[str, Any], BeforeValidator(_mapping)]
Seeds = Annotated[
    list[int], BeforeValidator(_seeds, json_schema_input_type=Annotated[int, Field(ge=1)] | list[NonNegativeInt])
]


class Section(BaseModel):
    """A mapping of declared keys: an unknown key, a missing required one or a non-mapping is refused by name."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    @model_validator(mode="before")
    @classmethod
    def _declared_keys(cls, data: Any) -> dict[str, Any]:
        data = _mapping(data)
        for key in data:
            if key not in cls.model_fields:
                fail(f"unknown key {key!r}; allowed: {', '.join(cls.model_fields)}")
        for key, declared in cls.model_fields.items():
            if declared.is_required() and key not in data:
                fail(f"missing required key {key!r}")
        return data


class Algorithm(Section):
    """A report row: an algorithm of ``ALGORITHMS``, its label and its settings."""

    name: one_of("algorithm", list(ALGORITHMS))
    label: Label | None = None
    training: Settings = {}


def _changed_keys(value: Any) -> dict[str, Any]:
    value = _mapping(value)
    if not value:
        fail("must name at least one env_config key that the change sets")
    return value


class TaskChange(Section):
    """From the ``after_episodes``-th training episode of a trial on, the env takes ``env_config`` (merged onto the
    environment entry's own): a change of task, in training and evaluation alike."""

    after_episodes: PositiveInt
    env_config: Annotated[dict[str, Any], BeforeValidator(_changed_keys)]


class Environment(Section):
    """A report column: an environment, its label, a thesis preset, its env_config, modules to import first and
    the changes of task during each trial (``schedule``, in order of ``after_episodes``)."""

    name: Label
    label: Label | None = None
    preset: one_of("preset", list(PRESETS)) | None = None
    env_config: Settings = {}
    modules: Annotated[list[Label], BeforeValidator(_list)] = []
    schedule: Annotated[list[TaskChange], BeforeValidator(_list)] = []

    @field_validator("schedule")
    @classmethod
    def _in_order(cls, schedule: list[TaskChange]) -> list[TaskChange]:
        points = [change.after_episodes for change in schedule]
        if points != sorted(set(points)):
            fail(f"after_episodes must rise from one change to the next, got {points}")
        return schedule


class Evaluation(Section):
    interval_env_steps: PositiveInt | None = None
    episodes: PositiveInt = 10
    explore: Annotated[bool, BeforeValidator(_flag("sample as in training", "greedy"))] = True
    stop_at_return: FiniteNumber | None = None


class Distribution(Section):
    """Exactly one of: ``choice: [values]``, ``uniform``/``loguniform``/``randint: [low, high]``."""

    RANGES: ClassVar[tuple[str, ...]] = ("uniform", "loguniform", "randint")

    choice: Annotated[list[Any], BeforeValidator(_non_empty_list)] | None = None
    uniform: list[float] | None = None
    loguniform: list[float] | None = None
    randint: list[int] | None = None

    @field_validator(*RANGES, mode="before")
    @classmethod
    def _range(cls, value: Any, info) -> list[float]:
        if value is None:
            return value
        if not isinstance(value, list) or len(value) != 2 or not all(map(_is_number, value)) or value[0] >= value[1]:
            fail(f"needs [low, high] numbers with low < high, got {value!r}")
        if info.field_name == "loguniform" and value[0] <= 0:
            fail(f"bounds must be > 0, got {value!r}")
        if info.field_name == "randint" and not all(isinstance(bound, int) for bound in value):
            fail(f"bounds must be integers, got {value!r}")
        return value

    @model_validator(mode="before")
    @classmethod
    def _exactly_one(cls, data: Any) -> Any:
        if not isinstance(data, Mapping) or len(data) != 1:
            fail(f"give exactly one distribution; allowed: {', '.join(DISTRIBUTIONS)}")
        return data

    @property
    def kind(self) -> str:
        return next(name for name in DISTRIBUTIONS if getattr(self, name) is not None)

    @property
    def values(self) -> list[Any]:
        return getattr(self, self.kind)

    def refusal(self, value: Any) -> str | None:
        """Why ``value`` cannot be a point of this distribution, or None if it can."""
        if self.kind == "choice":
            return None if value in self.choice else f"not among the choices {self.choice}"
        low, high = self.values
        if self.kind == "randint" and (isinstance(value, bool) or not isinstance(value, int)):
            return "must be an integer"
        if not _is_number(value) or not low <= value <= high:
            return f"must lie in [{low}, {high}]"
        return None


class Scheduler(Section):
    type: one_of("scheduler", ["asha", "none"])
    grace_period_env_steps: PositiveInt | None = None
    reduction_factor: Annotated[float, Field(gt=1)] = 2.0

    @field_validator("reduction_factor", mode="before")
    @classmethod
    def _above_one(cls, value: Any) -> float:
        if not _is_number(value) or value <= 1:
            fail(f"must be a number > 1, got {value!r}")
        return float(value)


class Search(Section):
    """A sampled space: Tune's random search on top of the grid, or Optuna's TPE; an optional early-stopping scheduler.

    ``objective`` is the metric both the search algorithm and the scheduler maximise. With ``optuna`` each
    sampled point trains once per seed and TPE learns from the mean over the seeds. ``start_points`` are
    points TPE trains first (a known good setting, so that the search starts from it rather than from random
    start-up points alone); a key a start point leaves out is sampled.
    """

    algorithm: one_of("search algorithm", list(SEARCH_ALGORITHMS)) = "random"
    objective: one_of("objective", list(OBJECTIVES)) = "eval_return"
    num_samples: PositiveInt = 1
    space: dict[str, Distribution]
    start_points: Annotated[list[Settings], BeforeValidator(_list)] = []
    scheduler: Scheduler = Scheduler(type="none")

    @field_validator("space", mode="before")
    @classmethod
    def _not_empty(cls, value: Any) -> dict[str, Any]:
        if not _mapping(value):
            fail(f"empty; give at least one key with a distribution ({', '.join(DISTRIBUTIONS)})")
        return value

    @model_validator(mode="after")
    def _start_points_in_space(self) -> Search:
        if not self.start_points:
            return self
        if self.algorithm != "optuna":
            fail(f"start_points needs algorithm: optuna (a {self.algorithm} search samples every point)")
        if len(self.start_points) > self.num_samples:
            fail(f"{len(self.start_points)} start_points exceed num_samples={self.num_samples}")
        for index, point in enumerate(self.start_points):
            for key, value in point.items():
                where = f"start_points[{index}].{key}"
                if key not in self.space:
                    fail(f"{where}: not a key of search.space ({', '.join(self.space)})")
                refusal = self.space[key].refusal(value)
                if refusal:
                    fail(f"{where}: {refusal}, got {value!r}")
        return self


class Resources(Section):
    num_env_runners: NonNegativeInt | None = None
    num_envs_per_env_runner: PositiveInt | None = None
    max_concurrent_trials: PositiveInt | None = None


class Checkpoint(Section):
    every_evaluations: PositiveInt = 1
    num_to_keep: PositiveInt = 2
    replay_buffer: (
        Annotated[
            bool,
            BeforeValidator(
                _flag("checkpoints hold the off-policy algorithms' replay buffers", "networks and optimisers only")
            ),
        ]
        | None
    ) = None


class Report(Section):
    auc_versus: Label | None = None


class Smoke(Section):
    """What ``--smoke`` replaces: one seed and a tiny budget unless given here."""

    seeds: Seeds | None = None
    budget_env_steps: PositiveInt | None = None
    evaluation: Evaluation | None = None
    search: Search | None = None


AlgorithmEntry = Annotated[Algorithm, BeforeValidator(_named, json_schema_input_type=str | Algorithm)]
EnvironmentEntry = Annotated[Environment, BeforeValidator(_named, json_schema_input_type=str | Environment)]


class ExperimentFile(Section):
    """An experiment: algorithms x environments x grid x seeds, each trained for ``budget_env_steps``."""

    name: Annotated[str, Field(pattern=NAME_PATTERN.pattern), BeforeValidator(_directory_safe)]
    description: str | None = None
    algorithms: Annotated[list[AlgorithmEntry], BeforeValidator(_non_empty_list)]
    environments: Annotated[list[EnvironmentEntry], BeforeValidator(_non_empty_list)]
    seeds: Seeds
    budget_env_steps: PositiveInt
    evaluation: Evaluation = Evaluation()
    training: Settings = {}
    grid: Annotated[dict[str, Annotated[list[Any], BeforeValidator(_non_empty_list)]], BeforeValidator(_mapping)] = {}
    search: Search | None = None
    resources: Resources = Resources()
    checkpoint: Checkpoint = Checkpoint()
    max_failures: NonNegativeInt = 2
    report: Report = Report()
    smoke: Smoke | None = None


def key_path(location: tuple[str | int, ...]) -> str:
    """``('algorithms', 1, 'name')`` -> ``algorithms[1].name``."""
    path = ""
    for part in location:
        path += f"[{part}]" if isinstance(part, int) else (f".{part}" if path else str(part))
    return path


def validate_section(model: type[BaseModel], document: Any, source: str, where: str = ""):
    """``model`` validated from ``document``; the first error as a ``SpecError`` with the file and key path."""
    try:
        return model.model_validate(document)
    except ValidationError as error:
        first = error.errors(include_url=False)[0]
        path = ".".join(part for part in (where, key_path(first["loc"])) if part) or "the file"
        raise SpecError(f"{source}: {path}: {first['msg']}") from None


def check_name(name: Any, source: str) -> None:
    """A ``SpecError`` unless ``name`` can name an experiment directory (``--name``)."""
    try:
        _directory_safe(name)
    except PydanticCustomError as error:
        raise SpecError(f"{source}: name: {error.message()}") from None


def json_schema() -> dict[str, Any]:
    """The JSON Schema of an experiment file."""
    return ExperimentFile.model_json_schema()
