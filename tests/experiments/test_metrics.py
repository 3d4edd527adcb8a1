"""V, AUC and Welch bolding on synthetic curves and samples with known answers."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from soc_rllib.experiments.metrics import (
    auc_normalised,
    auc_raw,
    bold_winner,
    clean_curve,
    curve_integral,
    final_return,
    mean_std,
    resample_curve,
    welch_p_value,
)

NAN = float("nan")


# ----------------------------------------------------------------------------- V


def test_final_return_is_the_last_point_after_sorting():
    assert final_return([1000, 0, 500], [3.0, 1.0, 2.0]) == 3.0


def test_final_return_skips_trailing_nan_and_is_nan_without_data():
    assert final_return([0, 500, 1000], [1.0, 2.5, NAN]) == 2.5
    assert math.isnan(final_return([0, 500], [NAN, NAN]))
    assert math.isnan(final_return([], []))


# ----------------------------------------------------------------------------- AUC


def test_constant_curve():
    steps, returns = [100, 500, 1000], [2.0, 2.0, 2.0]
    assert curve_integral(steps, returns, 1000) == pytest.approx(2000.0)
    assert auc_normalised(steps, returns, 1000) == pytest.approx(2.0)
    assert auc_raw(steps, returns, 1000) == pytest.approx(2.0)


def test_linear_ramp():
    assert auc_normalised([0, 1000], [0.0, 1.0], 1000) == pytest.approx(0.5)
    assert curve_integral([0, 250, 1000], [0.0, 0.25, 1.0], 1000) == pytest.approx(500.0)


def test_raw_auc_unit_is_return_times_thousand_env_steps():
    # Ramp 0 -> 1 over 10,000 steps: integral 5,000 return x steps = 5.0 x 1,000 steps.
    assert curve_integral([0, 10_000], [0.0, 1.0], 10_000) == pytest.approx(5000.0)
    assert auc_raw([0, 10_000], [0.0, 1.0], 10_000) == pytest.approx(5.0)
    assert auc_normalised([0, 10_000], [0.0, 1.0], 10_000) == pytest.approx(0.5)
    # Constant 1 over 250,000 steps: raw 250, normalised 1.
    assert auc_raw([50_000, 250_000], [1.0, 1.0], 250_000) == pytest.approx(250.0)


def test_held_at_first_value_before_the_first_point():
    # [0, 500] at r=1, then a ramp 1 -> 3: 500 + 1000 = 1500.
    assert curve_integral([500, 1000], [1.0, 3.0], 1000) == pytest.approx(1500.0)
    assert auc_normalised([500, 1000], [1.0, 3.0], 1000) == pytest.approx(1.5)


def test_held_at_last_value_after_the_last_point():
    # Ramp 0 -> 2 on [0, 500] (area 500), then 2 on [500, 1000] (area 1000).
    assert curve_integral([0, 500], [0.0, 2.0], 1000) == pytest.approx(1500.0)


def test_single_point_is_a_constant_curve():
    assert auc_normalised([300], [4.0], 1000) == pytest.approx(4.0)


def test_points_beyond_the_budget_only_shape_the_curve_up_to_it():
    # Ramp 0 -> 2 over [0, 2000] cut at 1000: r(1000) = 1, area 500.
    assert curve_integral([0, 2000], [0.0, 2.0], 1000) == pytest.approx(500.0)
    assert final_return([0, 2000], [0.0, 2.0]) == 2.0


def test_nan_points_are_dropped_before_integrating():
    assert auc_normalised([0, 500, 1000], [0.0, NAN, 1.0], 1000) == pytest.approx(0.5)
    # Without the drop the NaN would poison the integral; with it a NaN first point is simply absent.
    assert curve_integral([0, 500, 1000], [NAN, 1.0, 1.0], 1000) == pytest.approx(1000.0)
    assert math.isnan(auc_normalised([0, 1000], [NAN, NAN], 1000))


def test_unsorted_points_and_duplicate_steps():
    assert auc_normalised([1000, 0], [1.0, 0.0], 1000) == pytest.approx(0.5)
    # Two reports at step 0 (0 and 2) average to 1: constant 1.
    steps, values = clean_curve([0, 0, 1000], [0.0, 2.0, 1.0])
    np.testing.assert_allclose(steps, [0.0, 1000.0])
    np.testing.assert_allclose(values, [1.0, 1.0])
    assert auc_normalised([0, 0, 1000], [0.0, 2.0, 1.0], 1000) == pytest.approx(1.0)


def test_non_positive_budget_is_rejected():
    with pytest.raises(ValueError, match="budget"):
        curve_integral([0, 1], [1.0, 1.0], 0)


def test_resample_curve_holds_before_and_stops_after_reached():
    grid = [0, 250, 500, 750, 1000]
    partial = resample_curve([250, 500], [1.0, 2.0], grid)
    np.testing.assert_allclose(partial, [1.0, 1.0, 2.0, NAN, NAN])
    complete = resample_curve([250, 500], [1.0, 2.0], grid, reached_env_steps=1000)
    np.testing.assert_allclose(complete, [1.0, 1.0, 2.0, 2.0, 2.0])
    assert np.isnan(resample_curve([0], [NAN], grid)).all()


# ----------------------------------------------------------------------------- summaries and Welch


def test_mean_std_uses_ddof_one_and_ignores_nan():
    assert mean_std([1.0, 2.0, 3.0, NAN]) == pytest.approx((2.0, 1.0, 3))
    mean, std, n = mean_std([5.0])
    assert (mean, n) == (5.0, 1) and math.isnan(std)
    mean, std, n = mean_std([])
    assert n == 0 and math.isnan(mean) and math.isnan(std)


def test_welch_p_value_matches_scipy_and_handles_constants():
    a, b = [1.0, 2.0, 4.0], [2.0, 6.0, 7.0, 9.0]
    expected = stats.ttest_ind(a, b, equal_var=False).pvalue
    assert welch_p_value(a, b) == pytest.approx(expected)
    assert welch_p_value([1.0, 1.0, 1.0], [0.0, 0.0]) == 0.0
    assert welch_p_value([1.0, 1.0], [1.0, 1.0, 1.0]) == 1.0
    with pytest.raises(ValueError):
        welch_p_value([1.0], [1.0, 2.0])


def test_clear_winner_is_bold():
    assert bold_winner({"A": [10.0, 11.0, 12.0], "B": [1.0, 2.0, 3.0]}) == "A"
    assert bold_winner({"B": [1.0, 2.0, 3.0], "A": [10.0, 11.0, 12.0, NAN]}) == "A"


def test_identical_samples_are_a_tie():
    assert bold_winner({"A": [1.0, 2.0, 3.0], "B": [1.0, 2.0, 3.0]}) is None


def test_overlapping_samples_are_not_significant():
    # Means 5 vs 4.33, large spread: p is far above 0.05.
    assert welch_p_value([1.0, 5.0, 9.0], [2.0, 4.0, 7.0]) > 0.5
    assert bold_winner({"A": [1.0, 5.0, 9.0], "B": [2.0, 4.0, 7.0]}) is None


def test_the_winner_must_beat_every_other_algorithm():
    samples = {"A": [10.0, 11.0, 12.0], "B": [1.0, 2.0, 3.0], "C": [8.0, 11.0, 13.0]}
    assert bold_winner(samples) is None
    del samples["C"]
    assert bold_winner(samples) == "A"


def test_single_algorithm_and_single_samples_are_not_bold():
    assert bold_winner({"A": [10.0, 11.0, 12.0]}) is None
    assert bold_winner({"A": [10.0, 11.0, 12.0], "B": [NAN, NAN]}) is None
    # The best has one seed: nothing can be tested.
    assert bold_winner({"A": [100.0], "B": [1.0, 2.0, 3.0]}) is None
    # The only opponent has one seed: no test was made, so no bold.
    assert bold_winner({"A": [10.0, 11.0, 12.0], "B": [1.0]}) is None
    # A one-seed opponent is skipped when another opponent can be tested.
    assert bold_winner({"A": [10.0, 11.0, 12.0], "B": [1.0], "C": [1.0, 2.0, 3.0]}) == "A"


def test_zero_variance_samples():
    assert bold_winner({"A": [1.0, 1.0, 1.0], "B": [0.0, 0.0, 0.0]}) == "A"
    assert bold_winner({"A": [1.0, 1.0, 1.0], "B": [1.0, 1.0]}) is None
    # One constant, one varying: Welch is defined (t ~ 15.6, df 2, p ~ 0.004).
    assert welch_p_value([1.0, 1.0, 1.0], [0.0, 0.1, 0.2]) < 0.01
    assert bold_winner({"A": [1.0, 1.0, 1.0], "B": [0.0, 0.1, 0.2]}) == "A"
    # A constant best that does not stand out from a wide opponent is not bold.
    assert bold_winner({"A": [1.0, 1.0, 1.0], "B": [-3.0, 0.5, 4.0]}) is None


def test_first_at_or_above_is_the_first_success_and_nan_never_reaches():
    from soc_rllib.experiments.metrics import first_at_or_above

    assert first_at_or_above([0.1, float("nan"), 0.8, 0.9], 0.8) == 2
    assert first_at_or_above([float("nan"), 0.5], 0.8) is None
    assert first_at_or_above([], 0.0) is None
