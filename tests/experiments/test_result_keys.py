"""The Tune result of a trial: interval means of hand-made train() results, and names that match what RLlib logs."""

from __future__ import annotations

import math

import pytest
from fast_config import MINIGRID, fast_config
from ray.rllib.core import ALL_MODULES, DEFAULT_MODULE_ID
from ray.rllib.utils.metrics import (
    ENV_RUNNER_RESULTS,
    ENV_RUNNER_SAMPLING_TIMER,
    EPISODE_RETURN_MEAN,
    LEARNER_RESULTS,
    LEARNER_UPDATE_TIMER,
    NUM_ENV_STEPS_SAMPLED,
    NUM_ENV_STEPS_SAMPLED_LIFETIME,
    NUM_ENV_STEPS_STORED,
    NUM_ENV_STEPS_TRAINED,
    NUM_ENV_STEPS_TRAINED_LIFETIME,
    NUM_EPISODES_STORED,
    REPLAY_BUFFER_RESULTS,
    TIMERS,
)
from ray.tune.utils import flatten_dict

from soc_rllib import A2CConfig, OCConfig, PPOLSTMConfig, SACRecurrentConfig
from soc_rllib.algorithms.soc.columns import NUM_TRANSITIONS_TRAINED_LIFETIME, OPTION_STATS, active_mechanism_metric
from soc_rllib.experiments import result_keys as keys

# What RLlib's Learner logs besides the algorithm's metrics: counters and sync bookkeeping, not reported.
RLLIB_BOOKKEEPING_PREFIXES = ("num_", "weights_seq_no", "module_train_batch_size_mean", "diff_num_grad_updates")


def iteration(sampled, lifetime, *, trained=None, trained_lifetime=0, learner=None, update_s=None, extra=None):
    """A train() result as RLlib 2.61 shapes it: only what the runner reads."""
    result = {
        ENV_RUNNER_RESULTS: {
            NUM_ENV_STEPS_SAMPLED: sampled,
            NUM_ENV_STEPS_SAMPLED_LIFETIME: lifetime,
            EPISODE_RETURN_MEAN: 0.25,
        },
        TIMERS: {ENV_RUNNER_SAMPLING_TIMER: 0.5},
        **(extra or {}),
    }
    if trained is not None:
        result[LEARNER_RESULTS] = {
            ALL_MODULES: {NUM_ENV_STEPS_TRAINED: trained, NUM_ENV_STEPS_TRAINED_LIFETIME: trained_lifetime},
            DEFAULT_MODULE_ID: learner or {},
        }
    if update_s is not None:
        result[TIMERS][LEARNER_UPDATE_TIMER] = update_s
    return result


def test_interval_means_weight_learner_metrics_by_trained_and_timers_by_sampled_steps():
    interval = keys.IntervalMetrics(A2CConfig().environment(MINIGRID))
    interval.add(iteration(100, 100), train_s=1.0)  # before learning starts: no learner results
    interval.add(
        iteration(100, 200, trained=100, trained_lifetime=100, learner={"policy_loss": 1.0}, update_s=0.1), train_s=1.0
    )
    interval.add(
        iteration(200, 400, trained=300, trained_lifetime=400, learner={"policy_loss": 3.0}, update_s=0.4), train_s=2.0
    )
    values = interval.values()

    assert values[keys.LEARNER_PREFIX + "policy_loss"] == pytest.approx((100 * 1.0 + 300 * 3.0) / 400)
    assert values[keys.UPDATE_S] == pytest.approx((100 * 0.1 + 200 * 0.4) / 300)
    assert values[keys.SAMPLE_S] == pytest.approx(0.5)
    assert values[keys.ENV_STEPS_PER_S] == pytest.approx(400 / 4.0)
    assert (values[keys.ENV_STEPS], values[keys.STEP_AXIS], values[keys.ENV_STEPS_TRAINED]) == (400, 400, 400)
    assert values[keys.REPLAY_RATIO] == pytest.approx(1.0)
    assert values[keys.TRAIN_RETURN] == 0.25
    # Logged by no iteration of the interval: NaN, but present, so that the CSV columns never change.
    assert math.isnan(values[keys.LEARNER_PREFIX + "entropy"]) and math.isnan(values[keys.ITERATION_S])


def test_soc_family_reports_its_own_trained_counter_options_and_mechanisms():
    config = fast_config()
    mechanism = active_mechanism_metric(1, 2)
    learner = {"mean_beta": 0.2, "active_mechanisms": {"option_1": {"mechanism_2": 1.0}}}
    options = {"mean_duration_steps": 4.0, "termination_rate": 0.25}
    interval = keys.IntervalMetrics(config)
    interval.add(
        iteration(100, 100, trained=50, trained_lifetime=50, learner=learner, extra={OPTION_STATS: options}),
        train_s=1.0,
    )
    learner = {"mean_beta": 0.6, "active_mechanisms": {"option_1": {"mechanism_2": 0.0}}}
    options = {"mean_duration_steps": 1.0, "termination_rate": 1.0}
    buffer = {NUM_ENV_STEPS_STORED: 390, NUM_EPISODES_STORED: 9}
    extra = {OPTION_STATS: options, NUM_TRANSITIONS_TRAINED_LIFETIME: 640, REPLAY_BUFFER_RESULTS: buffer}
    interval.add(iteration(300, 400, trained=150, trained_lifetime=200, learner=learner, extra=extra), train_s=1.0)
    values = interval.values()

    assert values[keys.LEARNER_PREFIX + "mean_beta"] == pytest.approx((50 * 0.2 + 150 * 0.6) / 200)
    assert values[keys.LEARNER_PREFIX + mechanism] == pytest.approx(50 / 200)  # active in a quarter of the updates
    # Steps over calls: 100 steps in 25 calls, then 300 in 300 (not the step-weighted mean of 4 and 1, 1.75).
    assert values[keys.MEAN_OPTION_DURATION] == pytest.approx(400 / (25 + 300))
    assert values[keys.TERMINATION_RATE] == pytest.approx((100 * 0.25 + 300 * 1.0) / 400)
    # SOC's counter (padding included) is the one its replay_ratio setting targets, not RLlib's 200.
    assert values[keys.ENV_STEPS_TRAINED] == 640 and values[keys.REPLAY_RATIO] == pytest.approx(640 / 400)
    # The buffer's size at the report (the last iteration's), not a mean.
    assert (values[keys.REPLAY_BUFFER_ENV_STEPS], values[keys.REPLAY_BUFFER_EPISODES]) == (390, 9)
    set_by_the_runner = {
        keys.EVAL_RETURN,
        keys.AUC_TO_DATE,
        keys.EVALUATION_S,
        keys.EVALUATIONS,
        keys.TRIAL_KEY,
        keys.NODE_ID,
        keys.PID,
    }
    assert set(values) | set_by_the_runner == set(keys.trial_keys(config))


def test_per_option_durations_are_each_options_steps_over_its_calls():
    interval = keys.IntervalMetrics(fast_config(num_options=2))
    # Option 0: 60 steps in 3 calls, then 90 in 1; option 1: 40 steps in 20 calls, then 10 in 5.
    first = {
        "usage_option_0": 0.6,
        "mean_duration_option_0": 20.0,
        "usage_option_1": 0.4,
        "mean_duration_option_1": 2.0,
    }
    second = {
        "usage_option_0": 0.9,
        "mean_duration_option_0": 90.0,
        "usage_option_1": 0.1,
        "mean_duration_option_1": 2.0,
    }
    for options in (first, second):
        interval.add(iteration(100, 100, extra={OPTION_STATS: options}), train_s=1.0)
    values = interval.values()
    assert values[keys.OPTIONS_PREFIX + "mean_duration_option_0"] == pytest.approx(150 / 4)  # not (20 + 90) / 2
    assert values[keys.OPTIONS_PREFIX + "mean_duration_option_1"] == pytest.approx(50 / 25)
    assert values[keys.OPTIONS_PREFIX + "usage_option_0"] == pytest.approx(0.75)


def test_trial_keys_list_each_algorithms_own_learner_metrics():
    soc = keys.trial_keys(fast_config())
    assert keys.LEARNER_PREFIX + active_mechanism_metric(2, 3) in soc
    assert keys.LEARNER_PREFIX + active_mechanism_metric(3, 0) not in soc  # three options
    oc = keys.trial_keys(fast_config(OCConfig))
    assert not any("active_mechanisms" in key for key in oc) and keys.MEAN_OPTION_DURATION in oc
    a2c = keys.trial_keys(A2CConfig().environment(MINIGRID))
    assert keys.LEARNER_PREFIX + "vf_loss" in a2c and not any(key.startswith(keys.OPTIONS_PREFIX) for key in a2c)
    assert keys.REPLAY_BUFFER_ENV_STEPS in soc and keys.REPLAY_BUFFER_ENV_STEPS not in a2c  # on-policy: no buffer
    with pytest.raises(TypeError, match="has no reported_series"):
        keys.learner_metrics(object())


def learner_names_logged(config, iterations: int = 3) -> tuple[set[str], set[str]]:
    """(learner metric names, option statistic names) that a few train() calls of ``config`` logged."""
    algo = config.build_algo()
    try:
        learner, options = set(), set()
        for _ in range(iterations):
            result = algo.train()
            flat = flatten_dict(dict(result.get(LEARNER_RESULTS, {}).get(DEFAULT_MODULE_ID, {})), delimiter="/")
            learner |= {name for name in flat if not name.startswith(RLLIB_BOOKKEEPING_PREFIXES)}
            options |= set(result.get(OPTION_STATS, {}))
        return learner, options
    finally:
        algo.stop()


@pytest.mark.parametrize(
    "make_config",
    [
        pytest.param(fast_config, id="SOC"),
        pytest.param(lambda: fast_config(target_entropy="auto"), id="SOC-learned-alpha"),
        pytest.param(lambda: fast_config(target_option_duration=5.0), id="SOC-learned-margin"),
        pytest.param(lambda: fast_config(option_diversity=0.01), id="SOC-option-diversity"),
        pytest.param(lambda: fast_config(OCConfig), id="OC"),
        pytest.param(lambda: fast_config(SACRecurrentConfig), id="SAC"),
        pytest.param(
            lambda: A2CConfig().environment(MINIGRID).env_runners(num_env_runners=0).debugging(seed=0), id="A2C"
        ),
        pytest.param(
            lambda: (
                PPOLSTMConfig()
                .environment(MINIGRID)
                .env_runners(num_env_runners=0)
                .training(train_batch_size_per_learner=128, minibatch_size=64, num_epochs=1)
                .debugging(seed=0)
            ),
            id="PPO",
        ),
    ],
)
def test_named_metrics_are_exactly_what_the_algorithm_logs(ray_session, make_config):
    config = make_config()
    learner, options = learner_names_logged(config)
    assert learner == set(keys.learner_metrics(config))
    assert options == set(keys.option_metrics(config))
