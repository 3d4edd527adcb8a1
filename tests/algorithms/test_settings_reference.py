"""The settings reference: generated from the code, and the committed copy kept equal to it."""

from __future__ import annotations

import inspect
from pathlib import Path

import pytest

from soc_rllib.algorithms.settings_reference import (
    first_sentence,
    setting_descriptions,
    settings_reference,
    settings_table,
    training_keywords,
)
from soc_rllib.algorithms.soc.soc import SOCConfig

ROOT = Path(__file__).resolve().parents[2]


def test_the_committed_reference_is_what_the_code_generates():
    committed = (ROOT / "docs" / "settings.md").read_text()
    assert committed == settings_reference(), "regenerate it: soc-rllib settings > docs/settings.md"


def test_every_training_keyword_has_a_row_with_its_default_and_a_description():
    keywords = [parameter.name for parameter in training_keywords()]
    assert "num_options" in keywords and "mechanism_inputs" in keywords and "kwargs" not in keywords
    descriptions = setting_descriptions()
    missing = [name for name in keywords if not descriptions.get(name)]
    assert not missing, f"training()'s docstring has no Args entry for {missing}"
    table = settings_table("SOC")
    for name in keywords:
        row = next(line for line in table.splitlines() if line.startswith(f"| `{name}` |"))
        assert f"`{getattr(SOCConfig(), name)!r}`" in row or name == "replay_buffer_config", row
    oc = settings_table("OC")
    assert "| `state_abstraction` | `False` |" in oc and "| `state_abstraction` | `True` |" in table


def test_rows_give_the_thesis_value_and_the_allowed_choices():
    table = settings_table("SOC")
    rows = {line.split("|")[1].strip(" `"): line for line in table.splitlines() if line.startswith("| `")}
    assert "| 0.95 |" in rows["gamma"] and "| 0.005 |" in rows["tau"] and "moving-bandits 0.005" in rows["lr"]
    assert "'whole', 'split', 'tokens'" in rows["mechanism_inputs"]
    assert "any of 'JointP', 'SepV', 'SepComm'" in rows["sharing"]


def test_a_sentence_ends_at_a_full_stop_not_at_an_abbreviation():
    assert first_sentence("xi of eq. 3.18, added here. More.") == "xi of eq. 3.18, added here."
    assert first_sentence("ablations of Fig. 5-9 (Khetarpal et al. 2020), e.g. JointP. Rest") == (
        "ablations of Fig. 5-9 (Khetarpal et al. 2020), e.g. JointP."
    )


def test_the_cli_prints_the_table_and_refuses_another_algorithm(capsys):
    from soc_rllib.cli import main

    assert main(["settings", "OC"]) == 0
    assert capsys.readouterr().out == settings_table("OC")
    assert main(["settings"]) == 0
    assert capsys.readouterr().out == settings_reference()
    with pytest.raises(SystemExit):
        main(["settings", "PPO"])
    assert inspect.getdoc(settings_table)
