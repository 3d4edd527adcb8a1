"""The console script's commands that exist so far."""

from __future__ import annotations

import pytest

from soc_rllib.cli import main


def test_envs_lists_the_thesis_envs_with_their_spaces(capsys):
    assert main(["envs"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert len(lines) == 5
    assert lines[3].startswith("MovingBandits-v0\tobservation=Box(0.0, 1.0, (8,), float32)\taction=Discrete(5)")


def test_unknown_command_exits_with_usage_error():
    with pytest.raises(SystemExit) as error:
        main(["frobnicate"])
    assert error.value.code == 2
