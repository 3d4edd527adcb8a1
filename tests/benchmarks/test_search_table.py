"""benchmarks/search_table.py: a search's points ranked by what TPE learnt from, how each seed ended, importance."""

from __future__ import annotations

import pytest
from tiny_experiment import collected_search

from benchmarks import search_table

BUDGET = 2000


def point(lr: float, options: int) -> dict:
    return {"lr": lr, "num_options": options}


# (point, seed, env steps reached, last AUC, done): done marks a run ASHA stopped.
RUNS = [
    (point(0.0002, 2), 0, BUDGET, 0.4, False),
    (point(0.0002, 2), 1, BUDGET, 0.6, False),
    (point(0.0009, 3), 0, BUDGET, 0.9, False),
    (point(0.0009, 3), 1, BUDGET // 2, 0.7, True),
    (point(0.0005, 2), 0, BUDGET, 0.2, False),
    (point(0.0005, 2), 1, BUDGET // 2, 0.95, False),  # interrupted: the point is not ranked
    (point(0.0001, 3), 0, BUDGET // 2, 0.1, True),
    (point(0.0001, 3), 1, BUDGET // 2, 0.3, True),
    (point(0.0004, 2), 0, BUDGET, 0.3, False),
    (point(0.0004, 2), 1, BUDGET, 0.35, False),
]


def test_points_are_ranked_by_the_mean_of_their_seeds_last_objective_and_unended_ones_listed_last(tmp_path):
    _, directory = collected_search(tmp_path, samples=6, runs=RUNS, budget=BUDGET)
    points, _ = search_table.search_points(directory)
    ranked = [(p.settings["lr"], round(p.objective, 3)) for p in points]
    assert ranked == [(0.0009, 0.8), (0.0002, 0.5), (0.0004, 0.325), (0.0001, 0.2), (0.0005, 0.575)]

    text, _, _ = search_table.search_table(directory, target=0.8)
    rows = [line for line in text.splitlines() if line.startswith("| ") and not line.startswith("| rank")]
    assert rows[0].startswith("| 1 | 0.800 | budget, 0.90, 2k | stopped at 1k, 0.70, — | 0.0009 | 3 |")
    assert rows[-1].startswith("| — | 0.575 | budget, 0.20, — | not ended at 1k, 0.95, 1k |")
    assert "4 of 6 points ended on every seed (0, 1); 1 not" in text


def test_a_run_that_has_not_reported_yet_says_so(tmp_path):
    _, directory = collected_search(tmp_path, samples=2, runs=[(point(0.0002, 2), 0, BUDGET, 0.4, False)])
    (directory / "trials" / "OC_seed0_00000" / "result.json").write_text("")
    text, _, _ = search_table.search_table(directory, target=0.8)
    assert "| — | nan | no results yet, nan, — | not run |" in text


def test_importance_covers_every_searched_setting_and_needs_enough_points(tmp_path):
    _, directory = collected_search(tmp_path / "many", samples=6, runs=RUNS, budget=BUDGET)
    points, stored = search_table.search_points(directory)
    ranked = [p for p in points if p.ranked(stored["seeds"])]
    scores = search_table.importance(ranked, stored["search"]["space"])
    assert set(scores) == {"lr", "num_options"}
    assert sum(scores.values()) == pytest.approx(1.0)

    _, few = collected_search(tmp_path / "few", samples=6, runs=RUNS[:4], budget=BUDGET)
    text, points, stored = search_table.search_table(few, target=0.8)
    assert "No importance: 2 ranked points" in text
    search_table.write_figure(points, stored, tmp_path / "search.png")
    assert (tmp_path / "search.png").stat().st_size > 0


def test_a_grid_is_refused(tmp_path):
    (tmp_path / "grid").mkdir()
    (tmp_path / "grid" / "experiment_spec.json").write_text('{"name": "grid", "search": null, "trials": []}')
    with pytest.raises(SystemExit, match="not an Optuna search"):
        search_table.search_points(tmp_path / "grid")
