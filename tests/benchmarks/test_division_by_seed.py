"""benchmarks/division_by_seed.py: Cochran's Q over the study's rows, and how rows and seed families are read."""

from __future__ import annotations

import json
import math
import sys

import numpy as np
import pytest

from benchmarks.division_by_seed import cochran_q, division_table, family_summary, main, permutation_p


def test_cochran_q_on_a_hand_computed_table():
    # Treatment sums (3, 3, 0), block sums (2, 1, 2, 1), 6 in all: Q = 2 (3 * 18 - 36) / (18 - 10) = 4.5.
    outcomes = [[1, 1, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]]
    assert cochran_q(outcomes) == pytest.approx(4.5)
    assert math.isnan(cochran_q([[1, 1, 1], [0, 0, 0]])), "blocks all alike compare nothing"


def test_the_permutation_p_value_is_the_chance_of_a_q_as_large_under_shuffles():
    # One success a block, two treatments: both blocks pick one treatment (Q = 2) with probability 1/2.
    assert cochran_q([[1, 0], [1, 0]]) == pytest.approx(2.0)
    assert permutation_p([[1, 0], [1, 0]], permutations=20_000) == pytest.approx(0.5, abs=0.02)
    # Twelve blocks agreeing on one treatment of three: (1/3)^11 under the null, so p is the floor 1/(1+n).
    agreeing = np.tile([1, 0, 0], (12, 1))
    assert permutation_p(agreeing, permutations=999) == pytest.approx(1 / 1000)


def record(row, seed, divides):
    return {"row": row, "seed": seed, "divides": divides}


def test_rows_are_split_by_algorithm_and_seed_family_and_a_row_met_twice_must_agree():
    records = [
        record("SOC a", 100, True),
        record("SOC a", 101, False),
        record("SOC a", 0, True),  # the same row name on a confirmation seed: another family
        record("OC a", 100, False),
    ]
    table = division_table(records)
    assert table == {"SOC": {"SOC a": {100: True, 101: False, 0: True}}, "OC": {"OC a": {100: False}}}
    screen = family_summary(table["SOC"], (100, 101, 102))
    assert screen["rows"] == {"SOC a": {"100": True, "101": False}}
    assert screen["complete_rows"] == [] and "seed_test" not in screen, "a row short of a seed is not a block"
    assert screen["divides_share"] == {"100": 1.0, "101": 0.0, "102": None}
    assert family_summary(table["SOC"], (0, 1))["rows"] == {"SOC a": {"0": True}}
    with pytest.raises(ValueError, match="recorded twice"):
        division_table([record("SOC a", 100, True), record("SOC a", 100, False)])


def test_the_script_writes_the_table_and_the_test(tmp_path, capsys, monkeypatch):
    rows = {"SOC a": (1, 0, 0), "SOC b": (1, 0, 1), "SOC c": (1, 1, 0)}
    records = [record(name, seed, bool(v)) for name, values in rows.items() for seed, v in zip((100, 101, 102), values)]
    (tmp_path / "x_subtasks.json").write_text(json.dumps(records))
    out = tmp_path / "division.md"
    monkeypatch.setattr(sys, "argv", ["division_by_seed.py", str(tmp_path / "x_subtasks.json"), "--out", str(out)])
    main()
    written = json.loads(out.with_suffix(".json").read_text())
    screen = written["SOC"]["screen (DoorKey-5x5, 100k)"]
    # Seeds as treatments: sums (3, 1, 1), blocks (1, 2, 2), 5 in all: Q = 2 (3 * 11 - 25) / (15 - 9) = 8/3.
    assert screen["seed_test"]["q"] == pytest.approx(8 / 3)
    # Rows as treatments: sums (1, 2, 2), blocks (3, 1, 1): Q = 2 (3 * 9 - 25) / (15 - 11) = 1.
    assert screen["row_test"]["q"] == pytest.approx(1.0)
    assert screen["divides_share"] == {"100": 1.0, "101": pytest.approx(1 / 3), "102": pytest.approx(1 / 3)}
    assert "| SOC b | Y | n | Y |" in out.read_text()
    assert "Q = 2.67 (df 2)" in capsys.readouterr().out

    # Another family by name: seed 103 is in it, and a row without it is no block.
    records.append(record("SOC a", 103, True))
    (tmp_path / "x_subtasks.json").write_text(json.dumps(records))
    monkeypatch.setattr(
        sys, "argv", ["d.py", str(tmp_path / "x_subtasks.json"), "--out", str(out), "--seeds", "100,101,102,103"]
    )
    main()
    family = json.loads(out.with_suffix(".json").read_text())["SOC"]["these seeds"]
    assert family["complete_rows"] == ["SOC a"] and "seed_test" not in family
