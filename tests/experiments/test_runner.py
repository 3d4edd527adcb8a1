"""The Tune runner end to end: what each trial reports, and an interrupted experiment resuming."""

from __future__ import annotations

import csv
import json
import math
import os
import re
import signal
import struct
import subprocess
import sys
import time
from pathlib import Path

import pytest
from ray.rllib.core.learner.learner import ENTROPY_KEY, POLICY_LOSS_KEY, VF_LOSS_KEY
from tensorboardX.proto import event_pb2
from tiny_experiment import tiny_experiment

from soc_rllib import OCConfig
from soc_rllib.algorithms import presets
from soc_rllib.algorithms.soc.columns import (
    INTER_Q_LOSS,
    INTRA_Q_LOSS,
    POLICY_LOSS,
    TERMINATION_LOSS,
    active_mechanism_metric,
)
from soc_rllib.experiments import SpecError, build_report, load_spec, run_experiment
from soc_rllib.experiments import result_keys as keys
from soc_rllib.experiments.metrics import auc_normalised
from soc_rllib.experiments.report import TRIALS_FILE, load_experiment
from soc_rllib.experiments.runner import TUNER_STATE_FILE, _check_unchanged, write_spec
from soc_rllib.experiments.trial_config import build_algorithm_config

BUDGET = 2000
# Short trials one at a time; the file the checks of a changed plan read has four.
TINY = tiny_experiment("tiny", budget=BUDGET, algorithms="[OC, SOC]")
# Two of them, so that an interruption after the first finished trial finds one finished and one not.
TINY_TWO = tiny_experiment("tiny", budget=BUDGET)


def results_by_trial(experiment_dir: Path) -> dict[str, str]:
    """result.json text per trial key, for the trials whose results reached the budget."""
    finished = {}
    for path in experiment_dir.glob("*/result.json"):
        lines = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
        if lines and lines[-1]["env_steps"] >= BUDGET:
            finished[lines[-1]["trial_key"]] = path.read_text()
    return finished


def interrupt_after_first_finished_trial(command: list[str], experiment_dir: Path, env: dict) -> None:
    process = subprocess.Popen(command, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 240
        while not results_by_trial(experiment_dir) and process.poll() is None:
            assert time.monotonic() < deadline, "no trial finished in time"
            time.sleep(0.5)
        assert process.poll() is None, "the experiment ended before it could be interrupted"
        process.send_signal(signal.SIGINT)  # what Ctrl-C does: Tune saves its state and stops
        process.wait(timeout=120)
    finally:
        if process.poll() is None:
            process.kill()


def test_resume_skips_finished_trials_and_finishes_the_rest(ray_session, tmp_path):
    spec_path = tmp_path / "tiny.yaml"
    spec_path.write_text(TINY_TWO)
    storage = tmp_path / "results"
    experiment_dir = storage / "tiny"
    # The interrupted driver is another process on the suite's Ray instance.
    env = {**os.environ, "RAY_ADDRESS": ray_session.get_runtime_context().gcs_address}
    command = [sys.executable, "-m", "soc_rllib.cli", "tune", str(spec_path), "--storage", str(storage)]
    interrupt_after_first_finished_trial(command, experiment_dir, env)

    finished_before = results_by_trial(experiment_dir)
    assert len(finished_before) == 1
    # A partial experiment still has a report: the unfinished trials are named, not fatal.
    partial = build_report(experiment_dir)
    assert "seeds complete" in partial.markdown
    assert sum(len(group.complete) for group in partial.groups) == len(finished_before)

    with pytest.raises(SpecError, match="already exists; pass --resume"):
        run_experiment(spec_path, storage=storage)
    changed = tmp_path / "changed" / "tiny.yaml"
    changed.parent.mkdir()
    changed.write_text(TINY_TWO.replace("seeds: [0, 1]", "seeds: [0, 2]"))
    with pytest.raises(SpecError, match="no longer plans the trials"):
        run_experiment(changed, storage=storage, resume=True)
    summary = run_experiment(spec_path, storage=storage, resume=True, verbose=0)

    assert summary.num_errors == 0
    finished_after = results_by_trial(experiment_dir)
    assert len(finished_after) == 2
    for key, text in finished_before.items():
        assert finished_after[key] == text, f"{key} was run again"
    experiment = load_experiment(experiment_dir)
    assert not experiment.missing and len(experiment.runs) == 2
    assert all(group.n_planned == len(group.complete) == 2 for group in summary.report.groups)
    assert (experiment_dir / "report.md").is_file() and (experiment_dir / "report.csv").is_file()


TINY_OPTUNA = (
    TINY.replace("name: tiny", "name: tiny_optuna")
    .replace("algorithms: [OC, SOC]", "algorithms: [OC]")
    .replace("max_concurrent_trials: 1", "max_concurrent_trials: 2")
    + """search:
  algorithm: optuna
  objective: auc_to_date
  num_samples: 2
  space:
    lr: {loguniform: [0.0001, 0.001]}
    num_options: {choice: [2, 3]}
"""
)


def test_an_interrupted_optuna_search_resumes_with_every_point_on_every_seed(ray_session, tmp_path):
    spec_path = tmp_path / "tiny_optuna.yaml"
    spec_path.write_text(TINY_OPTUNA)
    storage = tmp_path / "results"
    experiment_dir = storage / "tiny_optuna"
    env = {**os.environ, "RAY_ADDRESS": ray_session.get_runtime_context().gcs_address}
    command = [sys.executable, "-m", "soc_rllib.cli", "tune", str(spec_path), "--storage", str(storage)]
    interrupt_after_first_finished_trial(command, experiment_dir, env)
    finished_before = {path: path.read_text() for path in experiment_dir.glob("*/result.json") if path.read_text()}
    assert list(experiment_dir.glob("searcher-state-*.pkl")), "Tune keeps the searcher's state to resume it"

    summary = run_experiment(spec_path, storage=storage, resume=True, verbose=0)

    assert summary.num_errors == 0
    points = {}
    for directory in experiment_dir.glob("OC_*"):
        params = json.loads((directory / "params.json").read_text())
        lines = [json.loads(line) for line in (directory / "result.json").read_text().splitlines() if line.strip()]
        assert lines[-1][keys.ENV_STEPS] >= BUDGET
        # The objective at each report is the normalised AUC of the trial's curve so far. An attempt cut off
        # by the interruption leaves its lines in result.json; the attempt that goes on starts from its last
        # checkpoint (or from nothing), and its count of evaluations says which of the earlier points it kept.
        curve = []
        for line in lines:
            curve = curve[: line[keys.EVALUATIONS] - 1] + [(line[keys.ENV_STEPS], line[keys.EVAL_RETURN])]
            steps, returns = zip(*curve, strict=True)
            assert line[keys.AUC_TO_DATE] == pytest.approx(auc_normalised(steps, returns, steps[-1]))
        seed = params["run"]["seeds"][params["__trial_index__"]]
        points.setdefault(json.dumps(params["search"], sort_keys=True), []).append(seed)
    assert sorted(map(sorted, points.values())) == [[0, 1], [0, 1]]  # two sampled points, each on both seeds
    for path, text in finished_before.items():
        if json.loads(text.splitlines()[-1])[keys.ENV_STEPS] >= BUDGET:
            assert path.read_text() == text, f"{path.parent.name} was run again"
    rows = [group for group in summary.report.groups if group.runs]
    assert len(rows) == 2 and all(len(group.complete) == 2 for group in rows)


@pytest.mark.parametrize(
    ("old", "new", "setting"),
    [
        ("episodes: 2", "episodes: 3", "eval_episodes"),
        ("interval_env_steps: 1000", "interval_env_steps: 500", "eval_interval_env_steps"),
        ("episodes: 2}", "episodes: 2, explore: false}", "eval_explore"),
        ("episodes: 2}", "episodes: 2, stop_at_return: 0.5}", "eval_stop_at_return"),
        (f"budget_env_steps: {BUDGET}", f"budget_env_steps: {2 * BUDGET}", "budget_env_steps"),
    ],
)
def test_resume_refuses_a_changed_budget_or_evaluation(tmp_path, old, new, setting):
    spec_path = tmp_path / "tiny.yaml"
    spec_path.write_text(TINY)
    experiment_dir = tmp_path / "results" / "tiny"
    experiment_dir.mkdir(parents=True)
    write_spec(load_spec(spec_path), str(experiment_dir))
    (experiment_dir / TUNER_STATE_FILE).write_bytes(b"")  # Tune's state: only its presence is checked first
    assert old in TINY
    spec_path.write_text(TINY.replace(old, new))
    with pytest.raises(SpecError, match=f"first difference: {setting}"):
        run_experiment(spec_path, storage=tmp_path / "results", resume=True)


def test_resume_refuses_a_changed_preset(tmp_path, monkeypatch):
    spec_path = tmp_path / "tiny.yaml"
    spec_path.write_text(
        TINY.replace("[MiniGrid-Empty-5x5-v0]", "[{name: MiniGrid-Empty-5x5-v0, preset: minigrid-empty}]")
    )
    experiment_dir = tmp_path / "results" / "tiny"
    experiment_dir.mkdir(parents=True)
    write_spec(load_spec(spec_path), str(experiment_dir))
    (experiment_dir / TUNER_STATE_FILE).write_bytes(b"")
    monkeypatch.setattr(presets, "DOMAIN_TUNED", {"minigrid-empty": {"tau": presets.Tuned(0.1, "a test's")}})
    started_with = re.escape(repr(OCConfig().tau))
    with pytest.raises(SpecError, match=rf"first difference: OC \| .* seed=0: tau {started_with} -> 0\.1"):
        run_experiment(spec_path, storage=tmp_path / "results", resume=True)


def test_resume_refuses_a_changed_class_default_that_an_older_plan_cannot_tell(tmp_path, monkeypatch):
    spec_path = tmp_path / "tiny.yaml"
    spec_path.write_text(TINY)
    experiment_dir = tmp_path / "results" / "tiny"
    experiment_dir.mkdir(parents=True)
    write_spec(load_spec(spec_path), str(experiment_dir))
    (experiment_dir / TUNER_STATE_FILE).write_bytes(b"")
    started_with = OCConfig().tau
    built = OCConfig.__init__

    def another_default(self, *args, **kwargs):
        built(self, *args, **kwargs)
        self.tau = 0.25

    monkeypatch.setattr(OCConfig, "__init__", another_default)
    shown = re.escape(f"tau {started_with!r} -> 0.25")
    with pytest.raises(SpecError, match=rf"first difference: OC \| .* seed=0: {shown} \(its preset or the code"):
        run_experiment(spec_path, storage=tmp_path / "results", resume=True)
    stored = json.loads((experiment_dir / "experiment_spec.json").read_text())
    del stored["class_defaults"]  # a plan stored before them: the changed default goes unseen, as it did then
    (experiment_dir / "experiment_spec.json").write_text(json.dumps(stored))
    _check_unchanged(load_spec(spec_path), str(experiment_dir))


def test_resume_needs_an_experiment(tmp_path):
    spec_path = tmp_path / "tiny.yaml"
    spec_path.write_text(TINY)
    with pytest.raises(SpecError, match="nothing to resume"):
        run_experiment(spec_path, storage=tmp_path, resume=True)


# One SOC and one A2C trial of two evaluations each; SOC learns from its 100th env step on.
OBSERVED = """
name: observed
algorithms:
  - name: SOC
    training: {num_steps_sampled_before_learning_starts: 100, train_batch_size_per_learner: 80, sequence_length: 10,
               burn_in_length: 2, replay_ratio: 4}
  - A2C
environments: [MiniGrid-Empty-5x5-v0]
seeds: [0]
budget_env_steps: 2000
evaluation: {interval_env_steps: 1000, episodes: 1}
resources: {num_env_runners: 0, num_envs_per_env_runner: 2, max_concurrent_trials: 1}
"""
# The series one watches to see whether a run is healthy, per algorithm.
LEARNER = keys.LEARNER_PREFIX
WATCHED = {
    "SOC": (
        *(LEARNER + name for name in (INTER_Q_LOSS, INTRA_Q_LOSS, POLICY_LOSS, TERMINATION_LOSS)),
        *(LEARNER + name for name in ("mean_inter_q", "mean_intra_q", "policy_entropy", "mean_beta", "alpha")),
        LEARNER + active_mechanism_metric(0, 0),
        keys.MEAN_OPTION_DURATION,
        keys.TERMINATION_RATE,
    ),
    "A2C": tuple(LEARNER + name for name in (POLICY_LOSS_KEY, VF_LOSS_KEY, ENTROPY_KEY)),
}
EVERY_TRIAL = (keys.REPLAY_RATIO, keys.ENV_STEPS_TRAINED, keys.ENV_STEPS_PER_S, keys.UPDATE_S, keys.SAMPLE_S)
TENSORBOARD_PREFIX = "ray/tune/"
EVALUATION_LINE = r"^(SOC|A2C) \| .*: [\d,]+ env steps, eval return -?\d+\.\d{3}, \d+ env steps/s$"


def tensorboard_scalars(directory: Path) -> dict[str, list[tuple[int, float]]]:
    """Every scalar of a trial's TensorBoard events file: tag -> [(step, value)] (TFRecord framing, Event protos)."""
    (path,) = directory.glob("events.out.tfevents*")
    data = path.read_bytes()
    scalars: dict[str, list[tuple[int, float]]] = {}
    position = 0
    while position < len(data):
        (length,) = struct.unpack_from("<Q", data, position)
        position += 12  # the length and its checksum
        event = event_pb2.Event.FromString(data[position : position + length])
        position += length + 4  # the record and its checksum
        for value in event.summary.value:
            scalars.setdefault(value.tag, []).append((event.step, value.simple_value))
    return scalars


def test_a_trial_ends_at_its_first_evaluation_that_reaches_stop_at_return(ray_session, tmp_path, capsys):
    """MiniGrid returns are never negative, so a target of -1 ends each trial at its first evaluation."""
    spec_path = tmp_path / "stopping.yaml"
    spec_path.write_text(
        TINY.replace("name: tiny", "name: stopping")
        .replace("algorithms: [OC, SOC]", "algorithms: [SOC]")
        .replace("seeds: [0, 1]", "seeds: [0]")
        .replace("episodes: 2}", "episodes: 2, stop_at_return: -1}")
    )
    summary = run_experiment(spec_path, storage=tmp_path / "results")
    assert summary.num_errors == 0
    assert "a trial ends at its first evaluation return >= -1" in capsys.readouterr().out
    (directory,) = summary.experiment_dir.glob("SOC_*")
    lines = [json.loads(line) for line in (directory / "result.json").read_text().splitlines() if line.strip()]
    assert len(lines) == 1 and 1000 <= lines[0][keys.ENV_STEPS] < BUDGET and lines[0][keys.EVAL_RETURN] >= 0
    assert list(directory.glob("checkpoint_*")), "the trial that stopped keeps its last state"


def test_every_trial_reports_its_learner_option_and_throughput_series(ray_session, tmp_path, capsys):
    spec_path = tmp_path / "observed.yaml"
    spec_path.write_text(OBSERVED)
    summary = run_experiment(spec_path, storage=tmp_path / "results")
    assert summary.num_errors == 0

    out = capsys.readouterr().out
    assert "trials: 2 (2 algorithms x 1 environments x 1 seeds)" in out and "4,000 in total" in out
    lines = re.findall(EVALUATION_LINE, out, re.MULTILINE)
    assert sorted(lines) == ["A2C", "A2C", "SOC", "SOC"]  # one line per trial per evaluation

    spec = load_spec(spec_path)
    for trial in spec.trials:
        (directory,) = summary.experiment_dir.glob(f"{trial.algorithm}_*")
        with (directory / "progress.csv").open() as handle:
            rows = list(csv.DictReader(handle))
        reported = keys.trial_keys(build_algorithm_config(trial, resources=spec.resources, eval_episodes=1))
        assert list(rows[0])[: len(reported)] == list(reported)  # fixed columns, in order
        assert len(rows) == 2
        scalars = tensorboard_scalars(directory)
        steps = [int(row[keys.ENV_STEPS]) for row in rows]
        for key in (*WATCHED[trial.algorithm], *EVERY_TRIAL):
            values = [float(row[key]) for row in rows]
            assert all(math.isfinite(v) for v in values), (trial.algorithm, key, values)
            # TensorBoard has the same series against env steps (Tune's step axis).
            series = scalars[TENSORBOARD_PREFIX + key]
            assert [step for step, _ in series] == steps, key
            assert [value for _, value in series] == pytest.approx(values, rel=1e-6), key
        assert all(float(row[keys.ENV_STEPS_PER_S]) > 0 for row in rows)

    with (summary.experiment_dir / TRIALS_FILE).open() as handle:
        trials = {row["algorithm"]: row for row in csv.DictReader(handle)}
    assert {row["status"] for row in trials.values()} == {"complete"}
    for row in trials.values():
        assert float(row["env_steps_per_s"]) > 0 and float(row["wall_clock_s"]) > 0
        assert math.isfinite(float(row["V"])) and Path(row["checkpoint"]).is_dir()
        assert row["checkpoint"] in summary.report.markdown  # the best (only) trial of its group
    assert float(trials["SOC"]["mean_option_duration_steps"]) >= 1 and trials["A2C"]["mean_option_duration_steps"] == ""
