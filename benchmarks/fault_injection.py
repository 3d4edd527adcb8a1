"""Fault injection: one experiment on the two-node local cluster, without faults and then under them.

The faulty run kills, at random times drawn from ``--seed``, remote EnvRunner processes, trial processes
(Tune's function trainables) and the worker node (``cluster/local.sh kill-worker``, the node started again
``--node-down-s`` later as an autoscaler would); ``--faults`` of them in all. Both runs use the same file
(``tune_configs/studies/fault_injection.yaml``); the table compares every trial's final env steps, final
evaluation return and wall-clock, lists every fault with what it hit, and checks that nothing was lost:
every trial at its budget, the report complete, each trial's evaluations numbered 1..n with env steps
strictly rising. Writes ``benchmarks/results/fault_injection.md``.

    python benchmarks/fault_injection.py [--faults 12] [--seed 0]
"""

from __future__ import annotations

import argparse
import os
import random
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import psutil

from soc_rllib.experiments import build_report, load_spec
from soc_rllib.experiments.report import RESULT_FILE, format_mean_std, read_results

REPO = Path(__file__).resolve().parents[1]
LOCAL_SH = REPO / "cluster" / "local.sh"
BIN = Path(sys.executable).parent
FAULT_KINDS = ("env_runner", "trial", "node")
PROCESS_TITLES = {"env_runner": "ray::SingleAgentEnvRunner", "trial": "ray::ImplicitFunc"}
"""The process titles Ray gives an EnvRunner actor and a Tune function trainable."""


@dataclass
class Fault:
    at_s: float
    kind: str
    pid: int | None
    node: str
    trial: str | None = None
    note: str = ""


@dataclass
class Run:
    name: str
    seconds: float
    results: dict[str, list[dict]]
    complete: bool
    report_lines: list[str]
    faults: list[Fault] = field(default_factory=list)


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


class LocalCluster:
    """``cluster/local.sh`` with a state dir and ports of its own."""

    def __init__(self) -> None:
        self.state_dir = Path(tempfile.mkdtemp(prefix="soc_faults_", dir="/tmp"))
        self.gcs_port = free_port()
        self.env = {
            **os.environ,
            "SOC_RLLIB_CLUSTER_DIR": str(self.state_dir),
            "SOC_RLLIB_GCS_PORT": str(self.gcs_port),
            "SOC_RLLIB_DASHBOARD_PORT": str(free_port()),
            "SOC_RLLIB_CLIENT_PORT": str(free_port()),
            "SOC_RLLIB_AGENT_PORT": str(free_port()),
            "RAY": str(BIN / "ray"),
        }

    def __call__(self, command: str) -> str:
        done = subprocess.run(
            [str(LOCAL_SH), command], env=self.env, capture_output=True, text=True, timeout=300, check=False
        )
        if done.returncode != 0:
            raise RuntimeError(f"local.sh {command}: {done.stderr}")
        return done.stdout.strip()

    def processes(self, title: str) -> list[psutil.Process]:
        """The cluster's processes whose title starts with ``title``, with the node each runs on."""
        sessions = set((self.state_dir / "session").read_text().split())
        found = []
        for process in psutil.process_iter(["cmdline"]):
            try:
                if str(os.getsid(process.pid)) in sessions and (process.info["cmdline"] or [""])[0].startswith(title):
                    found.append(process)
            except (psutil.Error, ProcessLookupError):
                continue
        return found

    def node_of(self, process: psutil.Process) -> str:
        """'worker' when the process descends from the worker node's raylet, else 'head'."""
        marker = str(self.state_dir / "ray-worker") + "/"
        try:
            for parent in process.parents():
                if any(marker in part for part in parent.cmdline()):
                    return "worker"
        except psutil.Error:
            pass
        return "head"


def results_by_trial(experiment_dir: Path) -> dict[str, list[dict]]:
    """Each trial's valid result lines (the report's reader), keyed by its trial key."""
    runs = {}
    for path in experiment_dir.glob(f"*/{RESULT_FILE}"):
        lines, _ = read_results(path)
        if lines:
            runs[lines[0]["trial_key"]] = lines
    return runs


class Injector(threading.Thread):
    """Kills one target after another at random gaps until ``count`` faults were made or ``stop`` is set."""

    def __init__(
        self, cluster: LocalCluster, experiment_dir: Path, budget: int, count: int, seed: int, gap_s, node_down_s
    ):
        super().__init__(daemon=True)
        self.cluster, self.experiment_dir, self.budget, self.count = cluster, experiment_dir, budget, count
        self.random = random.Random(seed)
        self.gap_s, self.node_down_s = gap_s, node_down_s
        self.faults: list[Fault] = []
        self.stop = threading.Event()
        self.started = time.monotonic()

    def run(self) -> None:
        # Every kind at least once, the rest drawn at random; a kind with no target now is tried again later.
        kinds = list(FAULT_KINDS) + [self.random.choice(FAULT_KINDS) for _ in range(self.count - len(FAULT_KINDS))]
        self.random.shuffle(kinds)
        while kinds and not self.stop.wait(self.random.uniform(*self.gap_s)):
            fault = self._inject(kinds[0])
            if fault is not None:
                self.faults.append(fault)
                kinds.pop(0)

    def _inject(self, kind: str) -> Fault | None:
        at = time.monotonic() - self.started
        if kind == "node":
            if not self.cluster.processes("ray::"):  # nothing running yet
                return None
            note = self.cluster("kill-worker")
            self.stop.wait(self.node_down_s)
            self.cluster("add-worker")
            return Fault(at, kind, None, "worker", note=f"{note}; a new worker node {self.node_down_s:g} s later")
        targets = self.cluster.processes(PROCESS_TITLES[kind])
        trial = None
        if kind == "trial":
            # A trial that has reported, so that its restart from a checkpoint is what the fault tests.
            reported = {
                lines[-1]["pid"]: key
                for key, lines in results_by_trial(self.experiment_dir).items()
                if lines[-1]["env_steps"] < self.budget
            }
            targets = [process for process in targets if process.pid in reported]
        if not targets:
            return None
        target = self.random.choice(targets)
        node = self.cluster.node_of(target)
        if kind == "trial":
            trial = reported[target.pid]
        try:
            os.kill(target.pid, signal.SIGKILL)
        except ProcessLookupError:
            return None
        return Fault(at, kind, target.pid, node, trial)


def run_once(spec_path: Path, faults: int, seed: int, gap_s, node_down_s) -> Run:
    cluster = LocalCluster()
    storage = cluster.state_dir / "storage"
    spec = load_spec(spec_path)
    name = spec.name
    cluster("up")
    injector = None
    try:
        env = {**cluster.env, "RAY_ADDRESS": f"127.0.0.1:{cluster.gcs_port}"}
        started = time.monotonic()
        driver = subprocess.Popen(
            [str(BIN / "soc-rllib"), "tune", str(spec_path), "--storage", str(storage), "--verbose", "0"],
            env=env,
            cwd=REPO,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        if faults:
            injector = Injector(cluster, storage / name, spec.budget_env_steps, faults, seed, gap_s, node_down_s)
            injector.start()
        driver.wait(timeout=6 * 3600)
        seconds = time.monotonic() - started
        if injector:
            injector.stop.set()
            injector.join(timeout=node_down_s + 60)
        report = build_report(storage / name)
        complete = driver.returncode == 0 and all(group.n_planned == len(group.complete) for group in report.groups)
        return Run(
            "with faults" if faults else "without faults",
            seconds,
            results_by_trial(storage / name),
            complete,
            [group.status_line() for group in report.groups],
            injector.faults if injector else [],
        )
    finally:
        cluster("down")


def cell(text: str) -> str:
    """Text for a markdown table cell: trial keys hold '|'."""
    return text.replace("|", "\\|")


def intact(lines: list[dict]) -> bool:
    """Evaluations numbered 1..n, env steps strictly rising: no evaluation row lost or repeated."""
    steps = [line["env_steps"] for line in lines]
    return [line["evaluations"] for line in lines] == list(range(1, len(lines) + 1)) and steps == sorted(set(steps))


def markdown(clean: Run, faulty: Run, budget: int, command: str) -> str:
    lines = [
        "# Fault injection on the two-node local cluster",
        "",
        f"    {command}",
        "",
        f"`tune_configs/studies/fault_injection.yaml` ({len(clean.results)} trials, {budget:,} env steps each, a checkpoint",
        "at every evaluation) on `cluster/local.sh`'s two nodes of one CPU each, once without faults and once",
        f"with {len(faulty.faults)} faults. Run {time.strftime('%Y-%m-%d')} on the project's two-core machine.",
        "",
        "## Faults",
        "",
        "| # | at (s) | kind | pid | node | trial hit | note |",
        "|---|---|---|---|---|---|---|",
    ]
    for index, fault in enumerate(faulty.faults, start=1):
        lines.append(
            f"| {index} | {fault.at_s:.0f} | {fault.kind} | {fault.pid or ''} | {fault.node} | {cell(fault.trial or '')} "
            f"| {fault.note} |"
        )
    lines += [
        "",
        "## Trials",
        "",
        (
            "| trial | env steps (without / with) | final eval return (without / with) | trial processes (with) "
            "| wall-clock s (without / with) | rows intact (with) |"
        ),
        "|---|---|---|---|---|---|",
    ]
    for key in sorted(clean.results):
        a, b = clean.results[key], faulty.results.get(key, [])
        last_b = b[-1] if b else {}
        lines.append(
            f"| {cell(key)} | {a[-1]['env_steps']:,} / {last_b.get('env_steps', 0):,} "
            f"| {a[-1]['eval_return']:.2f} / {last_b.get('eval_return', float('nan')):.2f} "
            f"| {len({line['pid'] for line in b})} "
            f"| {a[-1]['time_total_s']:.0f} / {last_b.get('time_total_s', float('nan')):.0f} "
            f"| {'yes' if b and intact(b) else 'NO'} |"
        )
    extra = faulty.seconds - clean.seconds
    returns = {run.name: [lines[-1]["eval_return"] for lines in run.results.values()] for run in (clean, faulty)}
    lines += [
        "",
        "## Summary",
        "",
        (
            f"- Experiment wall-clock: {clean.seconds:.0f} s without faults, {faulty.seconds:.0f} s with them: "
            f"{extra:+.0f} s, {extra / max(1, len(faulty.faults)):+.0f} s per fault."
        ),
        (
            f"- Final evaluation return over the trials: {format_mean_std(returns['without faults'])} without, "
            f"{format_mean_std(returns['with faults'])} with faults."
        ),
        (
            f"- Every trial at its budget and the report complete: without faults {'yes' if clean.complete else 'NO'}, "
            f"with faults {'yes' if faulty.complete else 'NO'}."
        ),
        "- Report status with faults: " + ("; ".join(faulty.report_lines) or "every planned trial complete") + ".",
        "- A trial's wall-clock is Tune's `time_total_s` at its last report; the experiment's is the driver's.",
    ]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--file", type=Path, default=REPO / "tune_configs" / "studies" / "fault_injection.yaml")
    parser.add_argument("--faults", type=int, default=12)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--gap-s", type=float, nargs=2, default=(15.0, 45.0), help="seconds between faults")
    parser.add_argument("--node-down-s", type=float, default=15.0)
    parser.add_argument("--out", type=Path, default=REPO / "benchmarks" / "results" / "fault_injection.md")
    args = parser.parse_args(argv)
    if args.faults < len(FAULT_KINDS):
        parser.error(f"--faults must be at least {len(FAULT_KINDS)}: one of each kind")
    spec = load_spec(args.file)
    clean = run_once(args.file, 0, args.seed, args.gap_s, args.node_down_s)
    faulty = run_once(args.file, args.faults, args.seed, args.gap_s, args.node_down_s)
    command = "python benchmarks/fault_injection.py " + " ".join(argv if argv is not None else sys.argv[1:])
    text = markdown(clean, faulty, spec.budget_env_steps, command.strip())
    args.out.write_text(text)
    print(text)
    return 0 if clean.complete and faulty.complete and len(faulty.faults) == args.faults else 1


if __name__ == "__main__":
    sys.exit(main())
