"""Per-domain hyperparameters of the thesis (Tables 5.2-5.5): the one source of truth.

The thesis used the same values for SOC, OC, A2C and A2C-RIM "when they
applied"; each algorithm's config takes the keys it knows from here.
"""

from __future__ import annotations

from types import MappingProxyType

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

PRESETS = MappingProxyType(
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


def preset(name: str) -> dict:
    """The full settings of preset ``name``: its env and every hyperparameter."""
    if name not in PRESETS:
        raise ValueError(f"unknown preset {name!r}; allowed: {', '.join(PRESETS)}")
    return {**THESIS_COMMON, **PRESETS[name]}
