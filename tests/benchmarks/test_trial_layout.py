"""benchmarks/trial_layout.py: each layout's cut-down experiment file."""

from __future__ import annotations

import pytest
import yaml

from benchmarks import trial_layout
from soc_rllib.experiments import parse_spec


@pytest.mark.parametrize("layout", list(trial_layout.LAYOUTS))
def test_each_layout_runs_the_same_trials_with_its_own_resources(layout):
    document = yaml.safe_load(trial_layout.SPEC.read_text())
    cut = trial_layout.layout_document(document, layout, ["SOC", "PPO-LSTM"], 2, 30_000, 10_000)
    spec = parse_spec(cut)
    assert [(t.algorithm, t.seed) for t in spec.trials] == [
        (row, seed) for row in ("SOC", "PPO-LSTM") for seed in (0, 1)
    ]
    assert spec.budget_env_steps == 30_000 and spec.eval_interval_env_steps == 10_000
    assert cut["resources"] == trial_layout.LAYOUTS[layout]
    assert spec.eval_episodes == document["evaluation"]["episodes"]


def test_a_row_the_file_lacks_is_refused():
    document = yaml.safe_load(trial_layout.SPEC.read_text())
    with pytest.raises(SystemExit, match="not all of them"):
        trial_layout.layout_document(document, "two_local", ["SOC", "DQN"], 1, 1000, 500)
