"""Metrics of an experiment: final performance V, learning-curve AUC, Welch bolding.

Every function here is pure numpy/scipy; nothing reads files (``report.loading`` does).

Units and definitions
---------------------
An evaluation curve is a list of points ``(s_i, r_i)``: ``s_i`` in env steps
(environment steps sampled by the trial so far) and ``r_i`` the mean evaluation
return at that point, in the environment's return units. Points whose return is
NaN (an evaluation that finished no episode) are dropped first; several points
at the same step are replaced by their mean.

V (``final_return``)
    The evaluation return at the last (finite) evaluation point, in return
    units. The report takes it only from complete trials (last ``env_steps``
    >= the budget).

AUC (``curve_integral``, ``auc_raw``, ``auc_normalised``)
    The curve ``r(s)`` over ``s`` in ``[0, B]`` (``B`` = the budget in env
    steps) is the linear interpolation between the points, held at ``r_1``
    before the first point and at the last value after the last point up to
    ``B``; points beyond ``B`` only shape the curve up to ``B``.

    * ``curve_integral`` = integral_0^B r(s) ds, in return x env steps;
    * raw AUC = integral / 1000, in "return x 1,000 env steps";
    * normalised AUC = integral / B, the mean of the curve, in return units
      (a curve constant at ``c`` has normalised AUC ``c`` and raw AUC
      ``c * B / 1000``).

    The integral is exact: the curve is piecewise linear and the trapezoid
    rule is evaluated on every knot in ``[0, B]``.

Summary over seeds (``mean_std``)
    mean and sample standard deviation (``ddof=1``, the estimate Welch's test
    uses) of the finite values; the std is NaN with fewer than two values.

Bolding (``welch_p_value``, ``bold_winner``)
    Per column (one environment, one metric) the algorithm with the highest
    mean is bold only if it has at least two samples, at least one other
    algorithm has at least two samples, and Welch's two-sided t-test
    (``scipy.stats.ttest_ind(equal_var=False)``) against *every* other
    algorithm with at least two samples gives ``p < 0.05`` with the best
    having the strictly higher mean. Algorithms with a single sample cannot be
    tested and are skipped as opponents (but one with the highest mean still
    takes the "best" place, so nothing is bold). A tie for the highest mean is
    never bold. Zero variance: when both samples are constant, different
    values count as significant (``p = 0``) and identical values as a tie
    (``p = 1``); when only one is constant Welch's statistic is still defined
    and scipy computes it.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping, Sequence

import numpy as np
from scipy import stats

AUC_RAW_UNIT_STEPS = 1000
"""Raw AUC is the curve's integral divided by this many env steps."""

ALPHA = 0.05
"""Significance level of the Welch bolding."""


def clean_curve(env_steps: Sequence[float], returns: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
    """Return the curve's points sorted by env steps, NaN returns dropped, duplicates averaged.

    ``env_steps`` are in env steps, ``returns`` in return units; both outputs are
    float arrays of equal length, the steps strictly increasing.
    """
    steps = np.asarray(env_steps, dtype=float).reshape(-1)
    values = np.asarray(returns, dtype=float).reshape(-1)
    if steps.shape != values.shape:
        raise ValueError(f"env_steps and returns differ in length: {steps.size} != {values.size}")
    keep = np.isfinite(steps) & np.isfinite(values)
    steps, values = steps[keep], values[keep]
    if steps.size == 0:
        return steps, values
    unique, inverse = np.unique(steps, return_inverse=True)
    if unique.size == steps.size:
        order = np.argsort(steps, kind="stable")
        return steps[order], values[order]
    sums = np.bincount(inverse, weights=values, minlength=unique.size)
    counts = np.bincount(inverse, minlength=unique.size)
    return unique, sums / counts


def final_return(env_steps: Sequence[float], returns: Sequence[float]) -> float:
    """V: the evaluation return (return units) at the last finite evaluation point.

    NaN when the curve has no finite point.
    """
    _, values = clean_curve(env_steps, returns)
    return float(values[-1]) if values.size else float("nan")


def curve_integral(env_steps: Sequence[float], returns: Sequence[float], budget_env_steps: float) -> float:
    """The integral of the evaluation curve over ``[0, budget]``, in return x env steps.

    See the module docstring for the curve (linear interpolation, held at the
    first value before the first point and at the last value after the last
    point). NaN when the curve has no finite point.
    """
    budget = float(budget_env_steps)
    if not np.isfinite(budget) or budget <= 0:
        raise ValueError(f"budget_env_steps must be a positive number of env steps, got {budget_env_steps!r}")
    steps, values = clean_curve(env_steps, returns)
    if steps.size == 0:
        return float("nan")
    inside = steps[(steps > 0) & (steps < budget)]
    knots = np.concatenate(([0.0], inside, [budget]))
    # np.interp holds the end values outside [steps[0], steps[-1]]: exactly our curve.
    curve = np.interp(knots, steps, values)
    return float(np.trapezoid(curve, knots))


def auc_raw(env_steps: Sequence[float], returns: Sequence[float], budget_env_steps: float) -> float:
    """Raw AUC: the curve's integral over ``[0, budget]`` / 1000, in return x 1,000 env steps."""
    return curve_integral(env_steps, returns, budget_env_steps) / AUC_RAW_UNIT_STEPS


def auc_normalised(env_steps: Sequence[float], returns: Sequence[float], budget_env_steps: float) -> float:
    """Normalised AUC: the curve's integral over ``[0, budget]`` / budget, the curve's mean in return units."""
    return curve_integral(env_steps, returns, budget_env_steps) / float(budget_env_steps)


def resample_curve(
    env_steps: Sequence[float],
    returns: Sequence[float],
    grid: Sequence[float],
    reached_env_steps: float | None = None,
) -> np.ndarray:
    """The evaluation curve evaluated on ``grid`` (env steps), in return units.

    Same curve as the AUC's (held at the first value before the first point),
    but NaN past ``reached_env_steps`` (default: the last point's step), so a
    partial trial contributes only up to where it got. Pass the budget as
    ``reached_env_steps`` for a complete trial to hold its last value up to
    the budget, as the AUC does. All NaN when the curve has no finite point.
    """
    points = np.asarray(grid, dtype=float)
    steps, values = clean_curve(env_steps, returns)
    if steps.size == 0:
        return np.full(points.shape, np.nan)
    reached = steps[-1] if reached_env_steps is None else float(reached_env_steps)
    out = np.interp(points, steps, values)
    out[points > reached] = np.nan
    return out


def mean_std(values: Sequence[float]) -> tuple[float, float, int]:
    """(mean, sample std with ddof=1, n) of the finite values, in the values' units.

    The mean is NaN when there is no finite value, the std when there are fewer than two.
    """
    data = np.asarray(values, dtype=float).reshape(-1)
    data = data[np.isfinite(data)]
    n = int(data.size)
    mean = float(np.mean(data)) if n else float("nan")
    std = float(np.std(data, ddof=1)) if n >= 2 else float("nan")
    return mean, std, n


def first_at_or_above(values: Sequence[float], target: float) -> int | None:
    """Index of the first value at or above ``target`` (an evaluation curve's first success); None if none.

    NaN (an evaluation that finished no episode) never reaches it.
    """
    hits = np.flatnonzero(np.asarray(values, dtype=float) >= target)
    return int(hits[0]) if hits.size else None


def welch_p_value(a: Sequence[float], b: Sequence[float]) -> float:
    """Two-sided p-value of Welch's t-test between samples ``a`` and ``b`` (finite values).

    Both samples need at least two values (else ``ValueError``). When both
    are constant the test is undefined; then different constants give 0.0
    (significant) and identical constants 1.0 (a tie).
    """
    x = np.asarray(a, dtype=float).reshape(-1)
    y = np.asarray(b, dtype=float).reshape(-1)
    x, y = x[np.isfinite(x)], y[np.isfinite(y)]
    if x.size < 2 or y.size < 2:
        raise ValueError("Welch's t-test needs at least two finite values in each sample")
    if np.ptp(x) == 0 and np.ptp(y) == 0:
        return 0.0 if x[0] != y[0] else 1.0
    with warnings.catch_warnings():
        # scipy warns of "catastrophic cancellation" for a constant sample; its variance is 0 all the same.
        warnings.simplefilter("ignore", RuntimeWarning)
        p = float(stats.ttest_ind(x, y, equal_var=False).pvalue)
    # Variances so small that scipy divides 0 by 0: same rule as for constants.
    if np.isnan(p):
        return 0.0 if np.mean(x) != np.mean(y) else 1.0
    return p


def bold_winner(samples: Mapping[str, Sequence[float]], alpha: float = ALPHA) -> str | None:
    """The algorithm to print in bold in one column, or None.

    ``samples`` maps each algorithm to its per-seed values of one metric in one
    environment (NaN values ignored). The rule is in the module docstring:
    the highest mean, with >= 2 samples, significantly higher (Welch, p <
    ``alpha``) than every other algorithm with >= 2 samples, of which there
    must be at least one; ties for the highest mean are never bold.
    """
    finite: dict[str, np.ndarray] = {}
    for name, values in samples.items():
        data = np.asarray(values, dtype=float).reshape(-1)
        data = data[np.isfinite(data)]
        if data.size:
            finite[name] = data
    if len(finite) < 2:
        return None
    means = {name: float(np.mean(data)) for name, data in finite.items()}
    best = max(means, key=means.__getitem__)
    if finite[best].size < 2:
        return None
    if any(means[name] == means[best] for name in means if name != best):
        return None
    opponents = [name for name in finite if name != best and finite[name].size >= 2]
    if not opponents:
        return None
    for name in opponents:
        if not (means[best] > means[name] and welch_p_value(finite[best], finite[name]) < alpha):
            return None
    return best
