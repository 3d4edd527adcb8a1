"""Experiment runner: YAML specs to Ray Tune, metrics (V, AUC) and reports."""

from soc_rllib.experiments.planning import plan
from soc_rllib.experiments.report import build_report
from soc_rllib.experiments.runner import RunSummary, run_experiment
from soc_rllib.experiments.schema import json_schema
from soc_rllib.experiments.spec import ExperimentSpec, SpecError, load_spec, parse_spec
from soc_rllib.experiments.trials import Trial

__all__ = [
    "ExperimentSpec",
    "RunSummary",
    "SpecError",
    "Trial",
    "build_report",
    "json_schema",
    "load_spec",
    "parse_spec",
    "plan",
    "run_experiment",
]
