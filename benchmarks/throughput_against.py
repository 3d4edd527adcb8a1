"""Training throughput of this checkout against another commit's, side by side on one machine.

Runs ``benchmarks/throughput.py`` of each code base (this checkout and a worktree
of the baseline commit, each with its own ``PYTHONPATH``) in alternation,
``--repeats`` times per row, so that both see the same machine state; reads each
run's table and writes the env steps/s of both, their ratio and the replay ratio
of every run to ``--out``. Both sides use their own defaults, so a change to the
defaults shows up too: compare the replay-ratio columns.

    git worktree add --detach /tmp/baseline <commit>
    python benchmarks/throughput_against.py /tmp/baseline --rows SOC,OC [--repeats 2]
"""

from __future__ import annotations

import argparse
import os
import platform
import re
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
ROW = re.compile(
    r"^\| (?P<row>[^|]+?) \| (?P<steps>[\d.]+) \| (?P<ratio>[\d.]+) \| (?P<seconds>[\d.]+) \|$", re.MULTILINE
)


def commit_of(checkout: Path) -> str:
    return subprocess.run(
        ["git", "-C", str(checkout), "log", "-1", "--format=%h %s"], capture_output=True, text=True, check=True
    ).stdout.strip()


def measure(checkout: Path, row: str, iterations: int) -> dict[str, float]:
    """One run of ``checkout``'s throughput.py for ``row``: env steps/s and replay ratio from its table."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "throughput.md"
        env = {**os.environ, "PYTHONPATH": str(checkout)}
        command = [sys.executable, str(checkout / "benchmarks" / "throughput.py"), "--rows", row]
        command += ["--iterations", str(iterations), "--out", str(out)]
        subprocess.run(command, env=env, cwd=checkout, check=True, capture_output=True, text=True)
        match = next(m for m in ROW.finditer(out.read_text()) if m["row"] == row)
    return {"steps_per_s": float(match["steps"]), "replay_ratio": float(match["ratio"])}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("baseline", type=Path, help="a checkout (worktree) of the baseline commit")
    parser.add_argument("--rows", default="SOC,OC")
    parser.add_argument("--repeats", type=int, default=2, help="runs per row and code base, alternating")
    parser.add_argument("--iterations", type=int, default=6, help="throughput.py's timed iterations")
    parser.add_argument("--out", type=Path, default=REPO / "benchmarks" / "results" / "throughput_against.md")
    args = parser.parse_args()

    sides = {"baseline": args.baseline.resolve(), "this checkout": REPO}
    runs: dict[tuple[str, str], list[dict[str, float]]] = {}
    for row in args.rows.split(","):
        for repeat in range(args.repeats):
            for side, checkout in sides.items():
                result = measure(checkout, row, args.iterations)
                runs.setdefault((row, side), []).append(result)
                print(f"{row} {side} run {repeat + 1}: {result}", flush=True)

    lines = [
        "# Training throughput against a baseline commit (`benchmarks/throughput_against.py`)",
        "",
        (
            f"Machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores. Each side runs its own "
            f"`benchmarks/throughput.py --rows ROW --iterations {args.iterations}` (MiniGrid-DoorKey-6x6, its own "
            f"defaults), {args.repeats} times per row, the two sides in alternation."
        ),
        "",
        f"- baseline: `{commit_of(sides['baseline'])}`",
        f"- this checkout: `{commit_of(REPO)}`",
        "",
        (
            "| row | baseline env steps/s (runs) | this checkout env steps/s (runs) | ratio of means "
            "| replay ratio, baseline / this |"
        ),
        "|---|---|---|---|---|",
    ]
    for row in args.rows.split(","):
        base, new = runs[(row, "baseline")], runs[(row, "this checkout")]
        base_mean = np.mean([r["steps_per_s"] for r in base])
        new_mean = np.mean([r["steps_per_s"] for r in new])
        shown = [", ".join(f"{r['steps_per_s']:.0f}" for r in side) for side in (base, new)]
        ratios = f"{base[0]['replay_ratio']:.1f} / {new[0]['replay_ratio']:.1f}"
        lines.append(
            f"| {row} | {base_mean:.0f} ({shown[0]}) | {new_mean:.0f} ({shown[1]}) | {new_mean / base_mean:.2f} "
            f"| {ratios} |"
        )
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
