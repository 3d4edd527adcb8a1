"""Per-domain hyperparameters: the one source of truth for presets and for SOC's departures from the thesis.

``THESIS_COMMON`` and ``THESIS_DOMAINS`` are the thesis's Tables 5.2-5.5. The
thesis used the same values for SOC, OC, A2C and A2C-RIM "when they applied";
each algorithm's config takes the keys it knows from a preset.

``DEPARTURES`` lists every setting whose library default differs from the
thesis, with the thesis's value and the measured reason (``benchmarks/results/doorkey_study.md``); ``DOMAIN_DEPARTURES`` the table values
of one domain that the library's preset replaces, the same way; ``DOMAIN_TUNED`` the library settings the
thesis does not print (such as ``replay_ratio``) that one domain's preset sets away from the config's default,
each with its measured reason. ``preset("minigrid-doorkey")`` is the thesis's domain values with the library's
settings; ``preset("minigrid-doorkey-thesis")`` is the thesis's values throughout (and the config's defaults
for what the thesis does not print), so a user can run either.
"""

from __future__ import annotations

from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

# Shared by every domain unless a table says otherwise (Tables 5.2-5.5).
THESIS_COMMON = MappingProxyType(
    {
        "gamma": 0.95,
        "num_options": 3,
        "num_mechanisms": 4,
        "top_k": 3,
        "mechanism_hidden_size": 6,
        "value_size": 32,
    }
)

THESIS_DOMAINS = MappingProxyType(
    {
        "minigrid-empty": {"env": "MiniGrid-Empty-Random-6x6-v0", "lr": 3e-4, "alpha": 5e-3},
        "minigrid-multiroom": {"env": "MiniGrid-MultiRoom-N2-S4-v0", "lr": 5e-4, "alpha": 1e-3},
        "minigrid-doorkey": {"env": "MiniGrid-DoorKey-6x6-v0", "lr": 5e-4, "alpha": 1e-3},
        "moving-bandits": {"env": "MovingBandits-v0", "lr": 5e-3, "alpha": 5e-3, "value_size": 16},
        "reacher": {
            "env": "SparseReacher-v0",
            "lr": 1e-3,
            "alpha": 1e-3,
            "num_mechanisms": 6,
            "top_k": 4,
            "value_size": 64,
        },
    }
)


@dataclass(frozen=True)
class Departure:
    """A library default that differs from the thesis: its value, the thesis's, and why (measured)."""

    value: Any
    thesis: Any
    reason: str


DEPARTURES = MappingProxyType(
    {
        "gamma": Departure(
            0.99,
            0.95,
            "with 0.95 the values of states a random policy needs ~100 steps from the goal are ~0.006, below "
            "the critics' noise; 0.99 together with td_lambda learns DoorKey-5x5 (study rows 1 -> 2)",
        ),
        "td_lambda": Departure(
            0.9,
            0.0,
            "one-step targets move a sparse reward back one step per target-network lag; Q(lambda) along the "
            "replayed sequence carries it back in one update (study rows 1 -> 2, changed with gamma)",
        ),
        "tau": Departure(
            0.05,
            0.005,
            "with one update per 40 env steps, tau 0.005 lags the targets ~200 updates (~8,000 env steps) "
            "behind the critics; 0.05 lags ~20 (study row 3, screened together with a learned alpha)",
        ),
        "option_value": Departure(
            "policy",
            "max",
            "with V = max, the termination advantage is never positive, so beta rises to 1 for every option; "
            "the expectation under the epsilon-greedy pi_Omega (eq. 3.15's own form) gives the greedy option "
            "a positive advantage (study row 4)",
        ),
        "termination_margin": Departure(
            0.002,
            0.0,
            "with xi = 0 options still end after ~1 step (beta -> 1); 0.002 keeps options of a few steps; "
            "0.01 makes beta -> 0, one option per episode, and stops learning (study rows 5, 6)",
        ),
    }
)
"""Settings of the SOC family whose defaults differ from the thesis (``gamma`` for every algorithm)."""

# With gamma 0.99 (a departure above) the time limit bootstraps, so the entropy of a uniform policy is worth
# up to alpha log|A| / (1 - gamma) in value: the thesis's alpha 5e-3 makes that as large as the unit reward.
# On Empty that made SOC unlearn the task; 1e-3, the thesis's alpha on DoorKey and MultiRoom, keeps it at a
# fifth. Moving Bandits keeps 5e-3: there 1e-3 learned 2 goals later and 5 goals no better (study section 8).
DOMAIN_DEPARTURES = MappingProxyType(
    {
        "minigrid-empty": MappingProxyType(
            {
                "alpha": Departure(
                    1e-3,
                    5e-3,
                    "at 5e-3 wandering uniformly is worth up to 5e-3 log 7 / 0.01 = 0.97, more than the goal's "
                    "~0.95: SOC learned the task, then to wander (its evaluation return fell back towards chance and "
                    "the policy entropy rose to log 7); 1e-3 bounds it at 0.19",
                ),
            }
        ),
    }
)
"""Per preset: table values the library's variant replaces, each with the thesis's value and the reason."""


@dataclass(frozen=True)
class Tuned:
    """A library setting the thesis does not print, set by one domain's preset away from the config's default."""

    value: Any
    reason: str


DOMAIN_TUNED = MappingProxyType(
    {
        "minigrid-doorkey": MappingProxyType(
            {
                "replay_ratio": Tuned(
                    64.0,
                    "the DoorKey search's confirmation on DoorKey-6x6 (search_doorkey.md, fourth and fifth pieces): "
                    "at 64 SOC reached eval 0.8 first on all 4 seeds run to the end, at 141k-201k env steps against "
                    "180k-460k at 32, which meets the rule fixed before the first run; OC takes it too, so that OC stays SOC "
                    "without state abstraction",
                ),
            }
        ),
    }
)
"""Per preset: library settings outside the thesis's tables that the domain's preset sets (not its -thesis one)."""

THESIS_SUFFIX = "-thesis"
PRESETS = MappingProxyType(
    {
        **{name: {**THESIS_COMMON, **domain} for name, domain in THESIS_DOMAINS.items()},
        **{name + THESIS_SUFFIX: {**THESIS_COMMON, **domain} for name, domain in THESIS_DOMAINS.items()},
    }
)
"""Every preset name and the domain's table values (before the departures: see :func:`preset`)."""


def library_default(key: str) -> Any:
    """The library's default of a setting listed in ``DEPARTURES``."""
    return DEPARTURES[key].value


def preset(name: str) -> dict:
    """The full settings of preset ``name``: its env and every hyperparameter.

    ``DOMAIN`` takes the library's departures and tuned settings, ``DOMAIN-thesis`` the thesis's values for the
    departures and the config's defaults for the rest.
    """
    if name not in PRESETS:
        raise ValueError(f"unknown preset {name!r}; allowed: {', '.join(PRESETS)}")
    thesis = name.endswith(THESIS_SUFFIX)
    domain = name.removesuffix(THESIS_SUFFIX)
    departures = {**DEPARTURES, **DOMAIN_DEPARTURES.get(domain, {})}
    chosen = {key: departure.thesis if thesis else departure.value for key, departure in departures.items()}
    tuned = {} if thesis else {key: setting.value for key, setting in DOMAIN_TUNED.get(domain, {}).items()}
    return {**PRESETS[name], **chosen, **tuned}
