"""The settings reference, generated from the code: every training setting of SOC and OC, one row each.

Each row is read off the code that uses it: the keyword of ``SOCConfig.training`` (its own, not RLlib's), the
config's default, the thesis's value (``presets.THESIS_COMMON``, ``THESIS_DOMAINS`` and ``DEPARTURES``), the allowed
values (the tuples ``validate()`` checks against, else the keyword's annotation) and the first sentence of its
``Args`` entry in ``training``'s docstring. ``soc-rllib settings SOC`` prints one table, ``soc-rllib settings``
both; ``docs/settings.md`` is a copy of the latter that a test keeps equal to it.
"""

from __future__ import annotations

import inspect
import re
from typing import Any

from soc_rllib.algorithms.oc import OCConfig
from soc_rllib.algorithms.presets import DEPARTURES, THESIS_COMMON, THESIS_DOMAINS
from soc_rllib.algorithms.soc.soc import OPTION_SELECTIONS, OPTION_VALUES, SHARING_MODES, SOCConfig
from soc_rllib.models.rim import MECHANISM_INPUTS, MECHANISM_SELECTIONS

CONFIGS = {"SOC": SOCConfig, "OC": OCConfig}
CHOICES = {
    "mechanism_selection": MECHANISM_SELECTIONS,
    "mechanism_inputs": MECHANISM_INPUTS,
    "option_selection": OPTION_SELECTIONS,
    "option_value": OPTION_VALUES,
}
"""Settings that take one of a few values: the tuples their validation reads."""
SUBSETS = {"sharing": SHARING_MODES}
"""Settings that take any subset of a few values."""
THESIS_BATCH = 100
"""Algorithm 1's batch of single transitions (Tables 5.2-5.5), against the library's batch of sequences."""
RLLIB_SETTINGS = {
    "lr": "The learning rate of every component without a rate of its own (``actor_lr``, ...).",
    "gamma": "The discount factor.",
    "grad_clip": "Each optimiser's gradient clipped to this global norm (None: no clipping).",
    "train_batch_size_per_learner": "Transitions per update: sequences of ``sequence_length`` steps, padding included.",
}
"""RLlib's own settings whose defaults SOC sets, with what they do here."""
ARGUMENT = re.compile(r"^ {12}(?P<names>[a-z_][a-z0-9_, ]*):(?P<text>.*)$")


def setting_descriptions() -> dict[str, str]:
    """Each keyword's first sentence, from the ``Args`` of ``SOCConfig.training``'s docstring."""
    lines = (SOCConfig.training.__doc__ or "").splitlines()
    entries: dict[str, list[str]] = {}
    names: list[str] = []
    for line in lines:
        match = ARGUMENT.match(line)
        if match:
            names = [name.strip() for name in match["names"].split(",")]
            for name in names:
                entries[name] = [match["text"].strip()]
        elif names and line.startswith(" " * 16):
            for name in names:
                entries[name].append(line.strip())
    return {name: first_sentence(" ".join(parts).strip()) for name, parts in entries.items()}


SENTENCE_END = re.compile(r"(?<!\beq)(?<!\bFig)(?<!\bal)(?<!e\.g)(?<!i\.e)\.(\s|$)")
"""A full stop that ends a sentence, not an abbreviation (eq., Fig., et al., e.g., i.e.)."""


def first_sentence(text: str) -> str:
    match = SENTENCE_END.search(text)
    return text[: match.start() + 1] if match else text


def training_keywords() -> list[inspect.Parameter]:
    """SOC's own keywords of ``training`` (RLlib's go through ``**kwargs``), in their order."""
    parameters = inspect.signature(SOCConfig.training).parameters.values()
    return [p for p in parameters if p.kind is inspect.Parameter.KEYWORD_ONLY]


def thesis_value(name: str) -> str:
    if name in THESIS_COMMON:
        return repr(THESIS_COMMON[name])
    if name in DEPARTURES:
        return repr(DEPARTURES[name].thesis)
    per_domain = {domain: values[name] for domain, values in THESIS_DOMAINS.items() if name in values}
    if per_domain:
        return "; ".join(f"{domain} {value!r}" for domain, value in per_domain.items())
    if name == "train_batch_size_per_learner":
        return f"{THESIS_BATCH} transitions"
    return ""


def allowed_values(parameter: inspect.Parameter) -> str:
    if parameter.name in CHOICES:
        return ", ".join(repr(value) for value in CHOICES[parameter.name])
    if parameter.name in SUBSETS:
        return "any of " + ", ".join(repr(value) for value in SUBSETS[parameter.name])
    return str(parameter.annotation).replace("'", "")


def shown(value: Any) -> str:
    if isinstance(value, type):
        return value.__name__
    if isinstance(value, dict):
        return "{" + ", ".join(f"{key!r}: {shown(item)}" for key, item in value.items()) + "}"
    return repr(value)


def settings_table(algorithm: str) -> str:
    """The markdown table of ``algorithm``'s (SOC or OC) training settings."""
    if algorithm not in CONFIGS:
        raise ValueError(f"unknown algorithm {algorithm!r}; the settings reference covers {', '.join(CONFIGS)}")
    config = CONFIGS[algorithm]()
    descriptions = setting_descriptions()
    rows = [
        f"## {algorithm}",
        "",
        (
            f"`{type(config).__name__}().training(...)`, or `training:` of an experiment file. Thesis values are "
            "Tables 5.2-5.5 (by domain where they differ); empty where the thesis prints none."
        ),
        "",
        "| setting | default | thesis | allowed | what it does |",
        "|---|---|---|---|---|",
    ]
    for name, text in RLLIB_SETTINGS.items():
        rows.append(f"| `{name}` | `{shown(getattr(config, name))}` | {thesis_value(name)} | number | {text} |")
    for parameter in training_keywords():
        name = parameter.name
        default = shown(getattr(config, name))
        description = descriptions.get(name, "").replace("|", "\\|")
        allowed = allowed_values(parameter).replace("|", "\\|")
        rows.append(f"| `{name}` | `{default}` | {thesis_value(name)} | {allowed} | {description} |")
    return "\n".join(rows) + "\n"


def settings_reference() -> str:
    """``docs/settings.md``: SOC's table, then OC's."""
    head = (
        "# Settings reference\n\n"
        "Generated by `soc-rllib settings > docs/settings.md` from the code "
        "(`soc_rllib/algorithms/settings_reference.py`); a test keeps this file equal to their output. "
        "RLlib's own settings (`lr`, `gamma`, `grad_clip`, ...) are set the same way; `lr` and `gamma` are "
        "listed among the thesis values in `soc_rllib/algorithms/presets.py`.\n\n"
    )
    return head + "\n".join(settings_table(name) for name in CONFIGS)
