"""The plan printed before Ray starts: trials, env steps, trials at once and the estimated time."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from soc_rllib.experiments import parse_spec, plan
from soc_rllib.experiments.algorithm_registry import ALGORITHMS
from soc_rllib.experiments.planning import (
    MEASURED_BATCH,
    MEASURED_ENV_STEPS_PER_S,
    MEASURED_REPLAY_RATIO,
    THROUGHPUT_ROW,
    THROUGHPUT_SOURCE,
    UPDATE_FIXED_TRANSITIONS,
    asha_rungs,
    asha_share,
    estimate_left,
    estimated_seconds,
    format_duration,
    trials_at_once,
)

REPO = Path(__file__).resolve().parents[2]


def spec(**changes):
    document = {
        "name": "planned",
        "algorithms": ["SOC", "A2C"],
        "environments": ["MiniGrid-Empty-5x5-v0"],
        "seeds": 3,
        "budget_env_steps": 50_400,
        "resources": {"num_env_runners": 0},
        **changes,
    }
    return parse_spec(document, source="planned.yaml")


def test_the_plan_states_trials_env_steps_trials_at_once_and_the_estimate():
    text = plan(spec(), cpus=2)
    assert "trials: 6 (2 algorithms x 1 environments x 3 seeds)" in text
    assert "50,400 per trial, 302,400 in total" in text
    assert "trials at once: 2 (up to 1 CPUs per trial, 2 CPUs on this machine)" in text
    # 3 SOC and 3 A2C trials at their rates measured on both cores: two one-CPU trials at a time
    # keep the same two cores busy, so they take as long as the trials one after another.
    soc, a2c = MEASURED_ENV_STEPS_PER_S["SOC"], MEASURED_ENV_STEPS_PER_S["A2C"]
    seconds = 3 * 50_400 / soc + 3 * 50_400 / a2c
    assert f"estimated wall-clock: {format_duration(seconds)} of training" in text
    assert THROUGHPUT_SOURCE in text and f"SOC {soc:g}, A2C {a2c:g} env steps/s" in text


def test_trials_at_once_follow_cpus_and_the_concurrency_cap():
    # SOC's default: the trial's process and one EnvRunner, 2 CPUs per trial.
    default = spec(resources={})
    assert trials_at_once(default, cpus=2) == (1, 2.0)
    assert trials_at_once(default, cpus=5) == (2, 2.0)
    assert trials_at_once(default, cpus=64) == (6, 2.0)  # no more than there are trials
    capped = spec(resources={"num_env_runners": 0, "max_concurrent_trials": 1})
    assert trials_at_once(capped, cpus=16) == (1, 1.0)
    assert estimated_seconds(capped, 1, 1.0) == pytest.approx(2 * estimated_seconds(spec(), 2, 1.0))
    assert estimated_seconds(default, 1, 2.0) == pytest.approx(estimated_seconds(spec(), 2, 1.0))


def test_an_off_policy_trial_is_estimated_at_its_replay_ratio():
    soc, a2c = MEASURED_ENV_STEPS_PER_S["SOC"], MEASURED_ENV_STEPS_PER_S["A2C"]
    # A2C, on-policy, has no replay ratio and keeps its rate.
    doubled = spec(algorithms=[{"name": "SOC", "training": {"replay_ratio": 2 * MEASURED_REPLAY_RATIO}}, "A2C"])
    assert estimated_seconds(doubled, 2, 1.0) == pytest.approx(3 * 50_400 * 2 / soc + 3 * 50_400 / a2c)
    preset = spec(algorithms=["OC"], environments=[{"name": "MiniGrid-DoorKey-5x5-v0", "preset": "minigrid-doorkey"}])
    assert estimated_seconds(preset, 2, 1.0) == pytest.approx(3 * 50_400 * 2 / MEASURED_ENV_STEPS_PER_S["OC"])


def test_a_larger_batch_is_estimated_at_its_lower_cost_per_trained_transition():
    soc = MEASURED_ENV_STEPS_PER_S["SOC"]
    doubled = spec(algorithms=[{"name": "SOC", "training": {"train_batch_size_per_learner": 2 * MEASURED_BATCH}}])
    # Half the updates at the same replay ratio, each costing the fixed part plus twice the per-transition part.
    ratio = (UPDATE_FIXED_TRANSITIONS + 2 * MEASURED_BATCH) / 2 / (UPDATE_FIXED_TRANSITIONS + MEASURED_BATCH)
    assert estimated_seconds(doubled, 2, 1.0) == pytest.approx(3 * 50_400 / soc * ratio)
    assert 0.70 < ratio < 0.76  # update_batch_speed.md measured 0.74x the seconds per env step at 2,560


def test_what_a_carried_over_run_has_left_is_estimated_without_the_carried_trials():
    planned = spec()
    soc_trials = {trial.trial_key for trial in planned.trials if trial.algorithm == "SOC"}
    a2c_seconds = 3 * 50_400 / MEASURED_ENV_STEPS_PER_S["A2C"]
    assert (
        estimate_left(planned, soc_trials, None, cpus=2)
        == f"what is left: about {format_duration(a2c_seconds)} of training"
    )
    assert (
        estimate_left(planned, {trial.trial_key for trial in planned.trials}, None, cpus=2) == "nothing left to train"
    )
    search = spec(search={"num_samples": 4, "space": {"lr": {"loguniform": [0.0001, 0.001]}}})
    one_point = estimated_seconds(search, 2, 1.0, samples=1)
    assert estimate_left(search, set(), 1, cpus=2) == f"what is left: about {format_duration(one_point)} of training"
    assert one_point == pytest.approx(estimated_seconds(search, 2, 1.0) / 4)


def test_a_trial_larger_than_the_machine_gets_no_estimate():
    text = plan(spec(algorithms=["PPO"], resources={}), cpus=2)  # RLlib's PPO: two EnvRunners, 3 CPUs
    assert "trials at once: 0" in text
    assert "a trial needs 3 CPUs and this machine has 2, so it cannot start here" in text


def test_the_throughput_table_is_the_measured_file():
    text = (REPO / THROUGHPUT_SOURCE).read_text()
    measured = {name: float(value) for name, value in re.findall(r"^\| ([\w-]+) \| (\d+) \|", text, re.MULTILINE)}
    assert {row: measured[row] for row in MEASURED_ENV_STEPS_PER_S} == MEASURED_ENV_STEPS_PER_S
    assert f"Off-policy rows: replay ratio {MEASURED_REPLAY_RATIO} trained transitions per env step" in text
    assert f"batches of {MEASURED_BATCH // 20} sequences x 20 steps" in text
    assert set(THROUGHPUT_ROW) == set(ALGORITHMS)
    assert set(THROUGHPUT_ROW.values()) - {None} <= set(MEASURED_ENV_STEPS_PER_S)


def test_an_algorithm_without_a_measured_speed_gets_no_estimate_but_the_plan_still_prints():
    planned = spec(algorithms=["SOC", "RLlib-SAC"], environments=["Pendulum-v1"])
    text = plan(planned, cpus=2)
    assert "trials: 6 (2 algorithms x 1 environments x 3 seeds)" in text
    assert f"estimated wall-clock: none: {THROUGHPUT_SOURCE} has no measured speed for RLlib-SAC" in text
    soc_trials = {trial.trial_key for trial in planned.trials if trial.algorithm_name == "SOC"}
    assert (
        estimate_left(planned, soc_trials, None, cpus=2) == "no estimate of what is left (RLlib-SAC: no measured speed)"
    )


@pytest.mark.parametrize(("seconds", "text"), [(42.4, "42 s"), (1000, "17 min"), (11_100, "3 h 05 min")])
def test_durations_are_rounded_as_an_estimate_deserves(seconds, text):
    assert format_duration(seconds) == text


def test_asha_rungs_and_the_share_of_the_budget_a_trial_trains_on_average():
    assert asha_rungs(50_000, 3, 300_000) == [50_000, 150_000]
    assert asha_rungs(10_000, 2, 40_000) == [10_000, 20_000]  # a rung at the budget stops nothing
    # All trials train to 50k, a third on to 150k, a ninth on to 300k: (50k + 100k/3 + 150k/9) / 300k.
    assert asha_share(50_000, 3, 300_000) == pytest.approx((50_000 + 100_000 / 3 + 150_000 / 9) / 300_000)
    assert asha_share(300_000, 3, 300_000) == 1.0


def test_a_search_with_asha_gets_its_share_of_the_estimate():
    search = {"num_samples": 4, "space": {"lr": {"loguniform": [0.0001, 0.001]}}}
    full = plan(spec(search=search), cpus=2)
    asha = {**search, "scheduler": {"type": "asha", "grace_period_env_steps": 12_600, "reduction_factor": 2}}
    text = plan(spec(search=asha), cpus=2)
    share = asha_share(12_600, 2, 50_400)
    assert f"with ASHA passing 1 in 2 at each rung (12,600, 25,200 env steps): {share:.0%} of the env steps" in text
    assert "with ASHA" not in full
