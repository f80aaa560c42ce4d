"""baselines/statistics.py against rliable's own functions (the `dev` extra installs it).

Point estimates, probabilities of improvement and profiles are deterministic: equal to
rliable's to float64 rounding. The intervals come from two different random samplers
(scipy's generator here, numpy's RandomState in rliable's arch bootstrap), so they agree
only to the Monte-Carlo error of a percentile from B resamples: the q-quantile's rank in
B draws has standard deviation sqrt(B q (1 - q)) (about 16 for B = 10 000, q = 0.025),
and two samplers' endpoints lie within 6 standard deviations of their difference (for
equal B, 6 * sqrt(2) * 16 ranks) but by chance once in about 10^9. The tolerance is the
width of that rank window in the statistic's bootstrap distribution, drawn in the test
by plain indexing with rliable's own metric functions.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from baselines.statistics import (
    STRATIFIED_RESAMPLES,
    aggregate_estimates,
    format_estimate,
    improvement_estimate,
    iqm,
    mean,
    median,
    optimality_gap,
    probability_of_improvement,
    profile_estimates,
    score_profile,
)
from gear_env.support.validation import InputError

rliable_library = pytest.importorskip("rliable.library", reason="the dev extra holds rliable")
from rliable import metrics  # noqa: E402

RUNS, TASKS = 10, 24
#: rliable's side of the probability-of-improvement and profile checks: its P(X > Y) loops
#: over tasks in Python, and this side's distribution of the same statistic is drawn as
#: many times. `_window` widens the tolerance for the smaller sample (by sqrt(11/6) = 1.35
#: from 2000 resamples), so the check stays one of the quantiles' resampling error.
RLIABLE_RESAMPLES = 1000
# arch (rliable's bootstrap) warns about its RandomState argument, which rliable passes
pytestmark = pytest.mark.filterwarnings("ignore:random_state is deprecated:FutureWarning")


def _scores(seed: int, runs: int = RUNS, shift: float = 0.0) -> np.ndarray:
    """Scores shaped like a benchmark's: mostly near 0.9, a tail below, some ties."""
    rng = np.random.default_rng(seed)
    x = 0.9 + shift - np.abs(rng.standard_t(3, size=(runs, TASKS))) * 0.08
    x[:, :3] = np.round(x[:, :3], 1)  # ties inside tasks, as a saturated controller gives
    return x


def _window(distribution: Any, q: float, ours: int, theirs: int) -> float:
    """How far the values of ``distribution`` move within 6 standard deviations of the
    q-quantile's rank (the larger side), for two samplers of ``ours`` and ``theirs`` resamples (the
    quantile estimates' variances q (1 - q) / (B f^2) add up)."""
    d = np.sort(np.asarray(distribution).ravel())
    n = d.size
    half = 6.0 * n * np.sqrt(q * (1.0 - q) * (1.0 / ours + 1.0 / theirs))
    mid = round(q * n)
    lo = int(max(0, np.floor(q * n - half)))
    hi = int(min(n - 1, np.ceil(q * n + half)))
    return float(max(d[hi] - d[mid], d[mid] - d[lo]))


def _resampled(x: np.ndarray, b: int, rng: np.random.Generator) -> np.ndarray:
    """``b`` stratified resamples of x: each task's runs drawn again, (b, runs, tasks)."""
    runs, tasks = x.shape
    return x[rng.integers(runs, size=(b, runs, tasks)), np.arange(tasks)]


def test_point_estimates_are_rliables():
    for seed in range(5):
        x = _scores(seed)
        assert iqm(x) == pytest.approx(metrics.aggregate_iqm(x), abs=1e-14)
        assert mean(x) == pytest.approx(metrics.aggregate_mean(x), abs=1e-14)
        assert median(x) == pytest.approx(metrics.aggregate_median(x), abs=1e-14)
        assert optimality_gap(x) == pytest.approx(metrics.aggregate_optimality_gap(x), abs=1e-14)
        ours = aggregate_estimates(x, resamples=200)
        assert ours["iqm"][0] == pytest.approx(metrics.aggregate_iqm(x), abs=1e-14)
        assert ours["optimality_gap"][0] == pytest.approx(
            metrics.aggregate_optimality_gap(x), abs=1e-14
        )


def test_probability_of_improvement_and_profiles_are_rliables():
    x, y = _scores(1), _scores(2, runs=6, shift=-0.02)
    assert probability_of_improvement(x, y) == pytest.approx(
        metrics.probability_of_improvement(x, y), abs=1e-14
    )
    assert probability_of_improvement(x, x) == pytest.approx(0.5, abs=1e-14)
    taus = np.linspace(0.0, 1.0, 21)
    np.testing.assert_allclose(
        score_profile(x, taus), rliable_library.score_distributions(x, taus), atol=1e-15
    )


def test_intervals_agree_with_rliables_to_the_resampling_error():
    x = _scores(3)
    b = STRATIFIED_RESAMPLES
    funcs = {
        "iqm": metrics.aggregate_iqm,
        "mean": metrics.aggregate_mean,
        "median": metrics.aggregate_median,
        "optimality_gap": metrics.aggregate_optimality_gap,
    }
    ours = aggregate_estimates(x, seed=0)
    resamples = _resampled(x, b, np.random.default_rng(7))
    for name, func in funcs.items():
        _, theirs = rliable_library.get_interval_estimates(
            {"a": x},
            lambda s, f=func: np.array([f(s)]),
            reps=b,
            random_state=np.random.RandomState(0),
        )
        low, high = theirs["a"][:, 0]
        dist = [func(r) for r in resamples]  # the statistic's bootstrap distribution
        assert abs(ours[name][1][0] - low) <= _window(dist, 0.025, b, b), name
        assert abs(ours[name][1][1] - high) <= _window(dist, 0.975, b, b), name


def _rliable_improvement_interval(x: np.ndarray, y: np.ndarray, reps: int) -> np.ndarray:
    _, theirs = rliable_library.get_interval_estimates(
        {"xy": [x, y]},
        lambda a, c: np.array([metrics.probability_of_improvement(a, c)]),
        reps=reps,
        random_state=np.random.RandomState(0),
    )
    return theirs["xy"][:, 0]


def test_improvement_and_profile_intervals_agree_with_rliables():
    x, y = _scores(4), _scores(5, shift=-0.03)
    b, b_rliable = STRATIFIED_RESAMPLES, RLIABLE_RESAMPLES
    point, ci = improvement_estimate(x, y, seed=0)
    low, high = _rliable_improvement_interval(x, y, b_rliable)
    rng = np.random.default_rng(8)
    rx, ry = _resampled(x, b_rliable, rng), _resampled(y, b_rliable, rng)
    dist = [probability_of_improvement(a, c) for a, c in zip(rx, ry, strict=True)]
    assert point > 0.5
    assert abs(ci[0] - low) <= _window(dist, 0.025, b, b_rliable)
    assert abs(ci[1] - high) <= _window(dist, 0.975, b, b_rliable)
    taus = np.array([0.6, 0.8, 0.9])
    profile, band = profile_estimates(x, taus, seed=0)
    _, pcis = rliable_library.create_performance_profile(
        {"a": x}, taus, reps=b_rliable, method="percentile"
    )
    np.testing.assert_allclose(profile, score_profile(x, taus))
    dist = np.array([score_profile(r, taus) for r in _resampled(x, b_rliable, rng)])
    for i in range(taus.size):
        assert abs(band[0, i] - pcis["a"][0, i]) <= _window(dist[:, i], 0.025, b, b_rliable)
        assert abs(band[1, i] - pcis["a"][1, i]) <= _window(dist[:, i], 0.975, b, b_rliable)


def test_improvement_over_one_deterministic_run_agrees_with_rliable():
    """A classical controller is one run: rliable resamples it trivially, this side holds
    it fixed; the intervals agree to the resampling error."""
    x, y = _scores(9), _scores(10, runs=1, shift=-0.02)
    b, b_rliable = STRATIFIED_RESAMPLES, RLIABLE_RESAMPLES
    point, ci = improvement_estimate(x, y, seed=0)
    assert point == pytest.approx(metrics.probability_of_improvement(x, y), abs=1e-14)
    low, high = _rliable_improvement_interval(x, y, b_rliable)
    rx = _resampled(x, b_rliable, np.random.default_rng(11))
    dist = [probability_of_improvement(a, y) for a in rx]
    assert abs(ci[0] - low) <= _window(dist, 0.025, b, b_rliable)
    assert abs(ci[1] - high) <= _window(dist, 0.975, b, b_rliable)
    mirrored = improvement_estimate(y, x, seed=0)
    assert mirrored[0] == pytest.approx(1 - point, abs=1e-14)


def test_one_run_has_no_interval_and_input_is_checked():
    x = _scores(6, runs=1)
    assert all(ci is None for _, ci in aggregate_estimates(x).values())
    assert improvement_estimate(x, x)[1] is None
    assert format_estimate((0.914, (0.8812, 0.93))) == "0.91 [0.88, 0.93]"
    assert format_estimate((0.914, None)) == "0.91"
    with pytest.raises(InputError, match="NaN or inf"):
        aggregate_estimates([[np.nan, 1.0]])
    with pytest.raises(InputError, match="runs, tasks"):
        aggregate_estimates([1.0, 2.0])
    with pytest.raises(InputError, match="same tasks"):
        probability_of_improvement(np.ones((2, 3)), np.ones((2, 4)))
    with pytest.raises(InputError, match="resamples must be"):
        aggregate_estimates(_scores(0), resamples=10)
