"""benchmarks/throughput_against.py reads the rows of the table benchmarks/throughput.py writes."""

from __future__ import annotations

from pathlib import Path

from benchmarks import throughput_against

BENCHMARKS = Path(__file__).parents[2] / "benchmarks"


def test_every_row_of_the_committed_throughput_table_is_read_with_its_numbers():
    text = (BENCHMARKS / "results" / "throughput.md").read_text()
    rows = {m["row"]: (float(m["steps"]), float(m["ratio"])) for m in throughput_against.ROW.finditer(text)}
    table = [line for line in text.splitlines() if line.startswith("| ") and line[2:3].isupper()]
    assert set(rows) == {line.split(" | ")[0][2:] for line in table}  # every algorithm row, not the header
    assert "SOC" in rows and rows["SOC"][0] > 0 and rows["SOC"][1] == 32.0
