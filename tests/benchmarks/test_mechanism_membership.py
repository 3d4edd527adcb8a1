"""benchmarks/mechanism_membership.py: each option's active mechanisms at the start of a run and at its end."""

from __future__ import annotations

import math

import pytest
import torch
from tiny_experiment import tiny_experiment

from benchmarks.mechanism_membership import active_sets, compare_tables, membership_of_run, selection_margins
from soc_rllib.experiments import run_experiment
from soc_rllib.experiments.report import load_experiment


def test_the_active_set_is_each_rows_top_k_in_ascending_order():
    table = torch.tensor([[0.1, 2.0, -1.0, 1.5], [3.0, 0.0, 0.2, 0.1]])
    assert active_sets(table, 2) == [[1, 3], [0, 2]]
    assert active_sets(table, 4) == [[0, 1, 2, 3], [0, 1, 2, 3]]


def test_the_margin_is_the_kth_logit_less_the_next():
    table = torch.tensor([[0.1, 2.0, -1.0, 1.5]])
    assert selection_margins(table, 2) == pytest.approx([1.5 - 0.1])
    assert selection_margins(table, 1) == pytest.approx([0.5])
    assert selection_margins(table, 4) == [math.inf]  # nothing is inactive


def test_a_change_of_order_within_the_top_k_is_no_change_of_set_but_a_swap_across_it_is():
    initial = torch.tensor([[2.0, 1.0, 0.0, -1.0], [2.0, 1.0, 0.0, -1.0]])
    final = torch.tensor([[1.0, 2.0, -1.0, 0.0], [2.0, -0.5, 0.0, -1.0]])
    first, second = compare_tables(initial, final, 2)
    assert (first["initial"], first["final"], first["changed"]) == ([0, 1], [0, 1], False)
    assert first["initial_margin"] == pytest.approx(1.0) and first["final_margin"] == pytest.approx(1.0)
    assert first["largest_logit_change"] == pytest.approx(1.0)
    assert (second["initial"], second["final"], second["changed"]) == ([0, 1], [0, 2], True)
    assert second["final_margin"] == pytest.approx(0.5)
    with pytest.raises(ValueError, match="differ in shape"):
        compare_tables(initial, final[:1], 2)


def test_the_rebuild_draws_the_runs_own_initial_weights(ray_session, tmp_path):
    # Learning starts after the budget, so the run's last checkpoint holds its initial weights: the rebuild
    # must find them exactly, tables and W^V alike.
    spec_path = tmp_path / "never_updated.yaml"
    spec_path.write_text(
        tiny_experiment("never_updated", budget=1000, seeds="[3]", algorithms="[SOC]").replace(
            "num_steps_sampled_before_learning_starts: 200", "num_steps_sampled_before_learning_starts: 5000"
        )
    )
    run_experiment(spec_path, storage=tmp_path / "results", verbose=0)
    (run,) = load_experiment(tmp_path / "results" / "never_updated").complete_runs()
    record = membership_of_run(run, eval_episodes=2)
    assert record["seed"] == 3
    assert len(record["options"]) == 3  # one row of W^P per option
    assert record["value_projection_correlation"] == pytest.approx(1.0)
    for option in record["options"]:
        assert option["initial"] == option["final"] and not option["changed"]
        assert option["largest_logit_change"] == 0.0
