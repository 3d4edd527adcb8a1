"""The console script: its commands, the tune plan and the --verbose levels."""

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


SPEC = """
name: planned
algorithms: [SOC, OC]
environments: [MiniGrid-Empty-5x5-v0, MiniGrid-Empty-6x6-v0]
seeds: 2
budget_env_steps: 3000
resources: {num_env_runners: 0}
"""


def test_tune_dry_run_prints_the_plan(tmp_path, capsys):
    path = tmp_path / "planned.yaml"
    path.write_text(SPEC)
    assert main(["tune", str(path), "--dry-run"]) == 0
    out = capsys.readouterr().out
    assert "trials: 8 (2 algorithms x 2 environments x 2 seeds)" in out
    assert "3,000 per trial, 24,000 in total" in out
    assert "estimated wall-clock:" in out


@pytest.mark.parametrize("level", ["3", "-1", "loud"])
def test_tune_refuses_an_unknown_verbose_level(tmp_path, capsys, level):
    path = tmp_path / "planned.yaml"
    path.write_text(SPEC)
    with pytest.raises(SystemExit) as error:
        main(["tune", str(path), "--verbose", level])
    assert error.value.code == 2
    assert "argument --verbose: invalid" in capsys.readouterr().err


def test_run_experiment_refuses_an_unknown_verbose_level_before_it_starts(tmp_path):
    from soc_rllib.experiments import run_experiment

    path = tmp_path / "planned.yaml"
    path.write_text(SPEC)
    with pytest.raises(ValueError, match=r"verbose must be one of \(0, 1, 2\), got 3"):
        run_experiment(path, storage=tmp_path, verbose=3)
    assert not (tmp_path / "planned").exists()
