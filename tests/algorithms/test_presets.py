"""The presets against the thesis's printed Tables 5.2-5.5, typed in here by hand.

``presets.py`` is the library's single source of the numbers; this file is an
independent transcription, so a typo in either shows up as a mismatch.
"""

from __future__ import annotations

import pytest

from soc_rllib.algorithms.presets import DEPARTURES, DOMAIN_DEPARTURES, DOMAIN_TUNED, PRESETS, THESIS_SUFFIX, preset

# Tables 5.2 (DoorKey and Multi-Room), 5.3 (EmptyRoom), 5.4 (Moving Bandit), 5.5 (Reacher-v2).
# "IM" is num_mechanisms, "Hidden Size" mechanism_hidden_size; every table prints 3 options and 0.95.
THESIS_TABLES = {
    "minigrid-doorkey": {"lr": 0.0005, "alpha": 0.001, "num_mechanisms": 4, "top_k": 3, "value_size": 32},
    "minigrid-multiroom": {"lr": 0.0005, "alpha": 0.001, "num_mechanisms": 4, "top_k": 3, "value_size": 32},
    "minigrid-empty": {"lr": 0.0003, "alpha": 0.005, "num_mechanisms": 4, "top_k": 3, "value_size": 32},
    "moving-bandits": {"lr": 0.005, "alpha": 0.005, "num_mechanisms": 4, "top_k": 3, "value_size": 16},
    "reacher": {"lr": 0.001, "alpha": 0.001, "num_mechanisms": 6, "top_k": 4, "value_size": 64},
}
EVERY_TABLE = {"num_options": 3, "mechanism_hidden_size": 6, "gamma": 0.95}
ENVIRONMENTS = {
    "minigrid-doorkey": "MiniGrid-DoorKey-6x6-v0",
    "minigrid-multiroom": "MiniGrid-MultiRoom-N2-S4-v0",
    "minigrid-empty": "MiniGrid-Empty-Random-6x6-v0",
    "moving-bandits": "MovingBandits-v0",
    "reacher": "SparseReacher-v0",
}


def test_every_thesis_domain_has_a_preset_and_its_thesis_variant():
    assert set(PRESETS) == set(THESIS_TABLES) | {name + THESIS_SUFFIX for name in THESIS_TABLES}


@pytest.mark.parametrize("domain", list(THESIS_TABLES))
def test_the_thesis_variant_is_the_printed_table(domain):
    settings = preset(domain + THESIS_SUFFIX)
    assert settings["env"] == ENVIRONMENTS[domain]
    for key, value in {**THESIS_TABLES[domain], **EVERY_TABLE}.items():
        assert settings[key] == value, key


@pytest.mark.parametrize("domain", list(THESIS_TABLES))
def test_the_library_preset_differs_from_the_table_only_in_the_listed_departures(domain):
    library, thesis = preset(domain), preset(domain + THESIS_SUFFIX)
    domain_departures = DOMAIN_DEPARTURES.get(domain, {})
    tuned = DOMAIN_TUNED.get(domain, {})
    assert set(library) - set(thesis) == set(tuned), "only the tuned settings are the library preset's alone"
    differing = {key for key in thesis if library[key] != thesis[key]}
    assert differing == set(DEPARTURES) | set(domain_departures)
    for key in {**THESIS_TABLES[domain], **EVERY_TABLE}.keys() - DEPARTURES.keys() - domain_departures.keys():
        assert library[key] == THESIS_TABLES[domain].get(key, EVERY_TABLE.get(key)), key
    for key, departure in domain_departures.items():
        assert (library[key], thesis[key]) == (departure.value, departure.thesis), key
        assert len(departure.reason) > 40, key


def test_tuned_settings_name_a_known_domain_and_differ_from_the_configs_default():
    from soc_rllib import SOCConfig

    assert set(DOMAIN_TUNED) <= set(PRESETS)
    for domain, settings in DOMAIN_TUNED.items():
        for key, setting in settings.items():
            assert getattr(SOCConfig(), key) != setting.value, (domain, key)
            assert preset(domain)[key] == setting.value, (domain, key)
            assert key not in preset(domain + THESIS_SUFFIX), (domain, key)
            assert len(setting.reason) > 40, (domain, key)
