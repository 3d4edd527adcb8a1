"""Does the seed decide whether options divide DoorKey, whatever the lever? Cochran's Q over the study's rows.

Reads the ``*_subtasks.json`` files that ``option_subtasks.py`` wrote for the options study (one record per
trial: its row, seed and whether two options each own a sub-task) and tables, per algorithm and seed family
(the screens' seeds, the confirmations' seeds), which seeds divide under which row. Records of one row name in
several files of a family (one setting run on some seeds in one section, the others in another) are one row. Rows that ran every seed of their family are the blocks of
Cochran's Q test, the seeds its treatments: under the null, within each row, which of its seeds divide does not
depend on the seed. The same test with rows and seeds swapped asks whether the row matters within each seed.
Its p-value is a permutation test's (each block's outcomes shuffled among the treatments), since the blocks are
few and small; the chi-square approximation is printed beside it. ``--seeds`` names another family (a study
of its own, such as the initialisation study's rows ``SOC init N``).

    python benchmarks/division_by_seed.py benchmarks/results/options_study/*_subtasks.json \\
        --out benchmarks/results/options_study/division_by_seed.md
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
from scipy import stats

SEED_FAMILIES = {"screen (DoorKey-5x5, 100k)": (100, 101, 102), "confirmation (DoorKey-6x6, 500k)": (0, 1, 2, 3, 4)}
PERMUTATIONS = 100_000


def _q(columns: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """Cochran's Q from the treatments' sums ``[..., treatments]`` and the blocks' sums (which shuffling keeps)."""
    treatments = columns.shape[-1]
    total = rows.sum()
    denominator = treatments * total - (rows**2).sum()
    if denominator == 0:  # every block all 0 or all 1: nothing to compare
        return np.full(columns.shape[:-1], np.nan)
    return (treatments - 1) * (treatments * (columns**2).sum(axis=-1) - total**2) / denominator


def cochran_q(outcomes: np.ndarray) -> float:
    """Cochran's Q of ``outcomes [blocks, treatments]`` (0/1); NaN when every block is all 0 or all 1."""
    outcomes = np.asarray(outcomes, dtype=float)
    return float(_q(outcomes.sum(axis=0), outcomes.sum(axis=1)))


def permutation_p(outcomes: np.ndarray, permutations: int = PERMUTATIONS, seed: int = 0) -> float:
    """P(Q >= the observed Q) when each block's outcomes are shuffled among the treatments."""
    outcomes = np.asarray(outcomes, dtype=float)
    observed = cochran_q(outcomes)
    if np.isnan(observed):
        return float("nan")
    order = np.random.default_rng(seed).random((permutations, *outcomes.shape)).argsort(axis=-1)
    shuffled = np.take_along_axis(np.broadcast_to(outcomes, order.shape), order, axis=-1)
    q = _q(shuffled.sum(axis=1), outcomes.sum(axis=1))
    return float((1 + np.count_nonzero(q >= observed - 1e-9)) / (1 + permutations))


def division_table(records: list[dict]) -> dict[str, dict[str, dict[int, bool]]]:
    """``{algorithm: {row: {seed: divides}}}``; a (row, seed) met twice must agree, or it is an error."""
    table: dict[str, dict[str, dict[int, bool]]] = {}
    for record in records:
        algorithm = record["row"].split()[0]
        seeds = table.setdefault(algorithm, {}).setdefault(record["row"], {})
        seed, divides = int(record["seed"]), bool(record["divides"])
        if seeds.get(seed, divides) != divides:
            raise ValueError(f"{record['row']} seed {seed} is recorded twice with different outcomes")
        seeds[seed] = divides
    return table


def family_summary(rows: dict[str, dict[int, bool]], seeds: tuple[int, ...]) -> dict | None:
    """The rows of one seed family, each seed's share of rows that divide, and the test on the complete rows."""
    members = {
        name: {seed: divides for seed, divides in outcome.items() if seed in seeds} for name, outcome in rows.items()
    }
    members = {name: outcome for name, outcome in members.items() if outcome}
    if not members:
        return None
    complete = [name for name, outcome in members.items() if set(outcome) == set(seeds)]
    outcomes = np.array([[members[name][seed] for seed in seeds] for name in complete], dtype=float)
    share = {seed: [outcome[seed] for outcome in members.values() if seed in outcome] for seed in seeds}
    summary = {
        "seeds": list(seeds),
        "rows": {name: {str(seed): outcome[seed] for seed in sorted(outcome)} for name, outcome in members.items()},
        "divides_share": {str(seed): (sum(v) / len(v) if v else None) for seed, v in share.items()},
        "rows_per_seed": {str(seed): len(v) for seed, v in share.items()},
        "complete_rows": complete,
    }
    if len(complete) >= 2:
        summary["seed_test"] = q_test(outcomes)  # seeds as treatments: does the seed matter, row by row?
        summary["row_test"] = q_test(outcomes.T)  # rows as treatments: does the row matter, seed by seed?
    return summary


def q_test(outcomes: np.ndarray) -> dict[str, float | None]:
    """Cochran's Q of ``outcomes [blocks, treatments]``, its chi-square and permutation p-values."""
    q = cochran_q(outcomes)
    finite = bool(np.isfinite(q))
    return {
        "q": q if finite else None,
        "df": outcomes.shape[1] - 1,
        "chi2_p": float(stats.chi2.sf(q, outcomes.shape[1] - 1)) if finite else None,
        "permutation_p": permutation_p(outcomes) if finite else None,
    }


def test_line(name: str, test: dict) -> str:
    if test["q"] is None:
        return f"{name}: every block alike, nothing to compare."
    return (
        f"{name}: Q = {test['q']:.2f} (df {test['df']}), permutation p = {test['permutation_p']:.4f}, "
        f"chi-square p = {test['chi2_p']:.4f}."
    )


def markdown(summaries: dict[str, dict[str, dict]]) -> str:
    lines = [
        "Which seeds divide DoorKey under which row (`option_subtasks.py`'s `divides`: two options each own a",
        "sub-task, > 50% of its steps). Y divides, n does not. Cochran's Q over the rows that ran every seed of the",
        f"family, both ways round; its p-value from {PERMUTATIONS:,} shuffles of each block's outcomes among the",
        "treatments (the chi-square approximation beside it).",
    ]
    for algorithm, families in summaries.items():
        for family, summary in families.items():
            seeds = summary["seeds"]
            lines += ["", f"## {algorithm}, {family}", ""]
            lines.append("| row | " + " | ".join(f"seed {seed}" for seed in seeds) + " |")
            lines.append("|---|" + "---|" * len(seeds))
            for name, outcome in summary["rows"].items():
                cells = [{True: "Y", False: "n"}.get(outcome.get(str(seed)), "") for seed in seeds]
                lines.append(f"| {name} | " + " | ".join(cells) + " |")
            shares = [
                ""
                if summary["divides_share"][str(s)] is None
                else f"{summary['divides_share'][str(s)]:.0%} of {summary['rows_per_seed'][str(s)]}"
                for s in seeds
            ]
            lines.append("| **rows that divide** | " + " | ".join(shares) + " |")
            if "seed_test" in summary:
                rows = len(summary["complete_rows"])
                lines += [
                    "",
                    f"Over the {rows} rows with every seed:",
                    "",
                    "- "
                    + test_line(
                        "the seed, within each row (seeds as treatments, rows as blocks)", summary["seed_test"]
                    ),
                    "- "
                    + test_line("the row, within each seed (rows as treatments, seeds as blocks)", summary["row_test"]),
                ]
            else:
                lines += ["", "Fewer than two rows ran every seed: no test."]
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("files", nargs="+", type=Path, help="option_subtasks.py JSON files")
    parser.add_argument("--out", type=Path, required=True, help="Markdown; the JSON goes beside it")
    parser.add_argument("--seeds", help="one family of these comma-separated seeds instead of the study's two")
    parser.add_argument("--family", default="these seeds", help="the --seeds family's name in the tables")
    args = parser.parse_args()
    families_seeds = {args.family: tuple(int(seed) for seed in args.seeds.split(","))} if args.seeds else SEED_FAMILIES
    records = [record for path in args.files for record in json.loads(path.read_text())]
    summaries = {}
    for algorithm, rows in division_table(records).items():
        families = {name: family_summary(rows, seeds) for name, seeds in families_seeds.items()}
        summaries[algorithm] = {name: summary for name, summary in families.items() if summary is not None}
    text = markdown(summaries)
    args.out.write_text(text)
    args.out.with_suffix(".json").write_text(json.dumps(summaries, indent=1))
    print(text)


if __name__ == "__main__":
    main()
