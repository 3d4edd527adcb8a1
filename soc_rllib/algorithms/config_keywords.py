"""Builder keywords that set the config attribute of the same name, written once in the signature."""

from __future__ import annotations

from typing import Any

from ray.rllib.utils.from_config import NotProvided

RLLIB_KEYWORDS = frozenset({"self", "kwargs", "__class__"})
"""What ``locals()`` holds at the top of a builder method besides its own keywords."""


def set_provided(config, keywords: dict[str, Any], skip: frozenset[str] = frozenset()) -> None:
    """``setattr(config, name, value)`` for each keyword given (not ``NotProvided``), but those in ``skip``.

    Call it with the builder's ``locals()`` taken as its first statement: every keyword of the signature
    is then a setting, and adding one means adding it to the signature and ``__init__`` only.
    """
    for name, value in keywords.items():
        if name not in RLLIB_KEYWORDS and name not in skip and value is not NotProvided:
            setattr(config, name, value)
