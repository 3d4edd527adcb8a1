"""benchmarks/termination_at_boundaries.py: beta at the first state of a new sub-task against elsewhere."""

from __future__ import annotations

import gzip
import json
import math

import pytest

from benchmarks.termination_at_boundaries import boundary_statistics, main, mean_off_diagonal


def episode(subtask, beta, fired):
    return {"steps": {"subtask": subtask, "beta": beta, "beta_fired": fired}}


def test_boundary_steps_are_the_first_states_of_a_new_sub_task_and_step_zero_is_left_out():
    stats = boundary_statistics(
        [
            episode(
                ["before_key", "before_key", "key_held", "key_held", "door_open"],
                [1.0, 0.1, 0.9, 0.3, 0.7],
                [True, False, True, False, False],
            )
        ]
    )
    assert (stats["boundary_steps"], stats["other_steps"]) == (2, 2)
    assert stats["beta_at_boundary"] == pytest.approx(0.8)
    assert stats["beta_elsewhere"] == pytest.approx(0.2), "step 0's beta of 1 is not counted"
    assert stats["ratio"] == pytest.approx(4.0)
    assert (stats["fired_at_boundary"], stats["fired_elsewhere"]) == (0.5, 0.0)
    assert math.isnan(stats["advantage_at_boundary"]), "an analysis without advantages gives none"


def test_the_termination_advantage_is_averaged_where_recorded():
    steps = episode(["before_key", "before_key", "key_held", "key_held"], [1.0, 0.2, 0.8, 0.2], [True] * 4)
    steps["steps"]["termination_advantage"] = [None, 0.01, -0.2, 0.03]
    stats = boundary_statistics([steps])
    assert stats["advantage_at_boundary"] == pytest.approx(-0.2)
    assert stats["advantage_elsewhere"] == pytest.approx(0.02)
    assert stats["advantage_spread"] == pytest.approx(0.01)


def test_episodes_without_a_boundary_give_no_ratio():
    stats = boundary_statistics([episode(["before_key"] * 3, [1.0, 0.2, 0.2], [True, False, False])])
    assert stats["boundary_steps"] == 0 and math.isnan(stats["ratio"])


def test_the_option_correlation_leaves_out_each_option_with_itself():
    assert mean_off_diagonal([[1.0, 0.2, 0.4], [0.2, 1.0, 0.6], [0.4, 0.6, 1.0]]) == pytest.approx(0.4)


@pytest.mark.parametrize("kept", [False, True], ids=["as_analyze_writes_it", "kept_gzipped"])
def test_the_script_reads_the_analyses_under_a_directory_by_their_trial_names(tmp_path, capsys, kept):
    run = tmp_path / "study_x" / "SOC_prior_0.1_DoorKey-6x6_seed3_ab12c_00001"
    run.mkdir(parents=True)
    analysis = {
        "statistics": {"duration": {"mean": 4.0}},
        "option_correlation": {"matrix": [[1.0, 0.5], [0.5, 1.0]]},
        "episode_details": [episode(["before_key", "key_held", "key_held"], [1.0, 0.6, 0.2], [True, True, False])],
    }
    if kept:
        (run / "option_analysis.json.gz").write_bytes(gzip.compress(json.dumps(analysis).encode()))
    else:
        (run / "option_analysis.json").write_text(json.dumps(analysis))
    (run / "option_analysis.json.bak").write_text("not an analysis")
    out = tmp_path / "boundaries.json"
    assert main([str(tmp_path), "--json", str(out)]) == 0
    (record,) = json.loads(out.read_text())
    assert (record["study"], record["row"], record["env"], record["seed"]) == (
        "study_x",
        "SOC prior 0.1",
        "DoorKey-6x6",
        3,
    )
    assert record["ratio"] == pytest.approx(3.0)
    assert "| study_x | SOC prior 0.1 | DoorKey-6x6 | 3 | 1 | 0.600 | 0.200 | 3.00 |" in capsys.readouterr().out
