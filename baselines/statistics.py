"""Aggregate statistics of normalised scores, as rliable recommends (Agarwal et al. 2021).

A score matrix is (runs, tasks): row r holds training run r's (or seed r's) normalised
score on each task, here each episode of an evaluation set (a context and a reset seed).
A deterministic classical controller is one run.

- Point estimates: the interquartile mean (IQM, the mean of the middle 50 % of all
  entries), the mean and the median of the per-task means, and the optimality gap
  ``gamma - mean(min(score, gamma))`` (how far below the optimum, 1, the runs fall).
  They are rliable's ``metrics.aggregate_*`` definitions (a test compares them).
- The probability of improvement ``P(X > Y)``: per task, the probability that a run of
  X scores above a run of Y (ties count a half: the Mann-Whitney U statistic over
  ``m n``), averaged over the tasks.
- Performance profiles: the fraction of all (run, task) entries above each threshold
  tau (rliable's score distributions).
- Intervals: 95 % percentile intervals from a stratified bootstrap, with
  :data:`STRATIFIED_RESAMPLES` resamples: each task's runs are drawn again with
  replacement, independently per task (``scipy.stats.bootstrap`` with one sample per
  task column, unpaired), so every task keeps its weight. A probability of improvement
  resamples both matrices so, each independently. A single run, or no spread, has no
  interval (None).

Estimates are printed to two decimals (:func:`format_estimate`): with 10 runs the
intervals' third decimal moves between resampling seeds.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy import stats

from gear_env.support.validation import InputError

__all__ = [
    "AGGREGATES",
    "CONFIDENCE",
    "STRATIFIED_RESAMPLES",
    "Estimate",
    "aggregate_estimates",
    "format_estimate",
    "improvement_estimate",
    "iqm",
    "mean",
    "median",
    "optimality_gap",
    "probability_of_improvement",
    "profile_estimates",
    "score_profile",
]

#: Resamples of every stratified-bootstrap interval (rliable's examples use 50 000; at
#: 10 000 the percentile endpoints move by about 0.1 of an interval's width).
STRATIFIED_RESAMPLES = 10_000
#: Coverage of the intervals.
CONFIDENCE = 0.95
#: Resamples per vectorised call of the statistic (bounds the memory: a batch holds
#: ``BATCH x runs x tasks`` floats).
BATCH = 500

#: An estimate: the point, and the interval's (low, high) or None.
Estimate = tuple[float, tuple[float, float] | None]


def _matrix(scores: Any, name: str = "scores") -> NDArray[np.float64]:
    x = np.asarray(scores, dtype=float)
    if x.ndim != 2 or x.size == 0:
        raise InputError(f"{name} is a (runs, tasks) matrix and not empty, got shape {x.shape}")
    if not np.all(np.isfinite(x)):
        raise InputError(f"{name} holds NaN or inf")
    return x


def iqm(scores: Any, axis: int | None = None) -> Any:
    """Interquartile mean of all entries (25 % trimmed from each end)."""
    return stats.trim_mean(scores, 0.25, axis=axis)


def mean(scores: Any) -> float:
    """Mean over the tasks of each task's mean over the runs."""
    return float(np.mean(np.mean(_matrix(scores), axis=0)))


def median(scores: Any) -> float:
    """Median over the tasks of each task's mean over the runs."""
    return float(np.median(np.mean(_matrix(scores), axis=0)))


def optimality_gap(scores: Any, gamma: float = 1.0) -> float:
    """``gamma - mean(min(scores, gamma))``: 0 when every entry reaches ``gamma``."""
    return float(gamma - np.mean(np.minimum(_matrix(scores), gamma)))


def probability_of_improvement(x: Any, y: Any) -> float:
    """P(X > Y), averaged over the tasks; ``x`` and ``y`` are (runs, tasks) matrices with
    the same tasks (their runs may differ in number)."""
    a, b = _matrix(x, "x"), _matrix(y, "y")
    if a.shape[1] != b.shape[1]:
        raise InputError(f"x and y must score the same tasks, got {a.shape[1]} and {b.shape[1]}")
    return float(_improvement(a.T, b.T))


def _improvement(a: NDArray[np.float64], b: NDArray[np.float64]) -> Any:
    """P(a > b) + P(a = b) / 2 per task, averaged over tasks; a, b: (..., tasks, runs)."""
    greater = a[..., :, None] > b[..., None, :]
    equal = a[..., :, None] == b[..., None, :]
    return np.mean(greater + 0.5 * equal, axis=(-1, -2)).mean(axis=-1)


def score_profile(scores: Any, taus: Any) -> NDArray[np.float64]:
    """The fraction of all entries above each threshold of ``taus``."""
    x = _matrix(scores)
    t = np.asarray(taus, dtype=float)
    return np.mean(x.ravel()[None, :] > t[:, None], axis=1)


def _pooled(columns: tuple[Any, ...], axis: int) -> Any:
    """The resampled columns side by side: (..., runs * tasks), task-major."""
    return np.concatenate(columns, axis=axis)


def _by_task(columns: tuple[Any, ...], axis: int) -> Any:
    """The resampled columns stacked: (..., tasks, runs)."""
    return np.stack(columns, axis=axis - 1 if axis < 0 else axis)


#: The aggregates :func:`aggregate_estimates` reports, as functions of the stacked
#: (..., tasks, runs) resample.
AGGREGATES: dict[str, Callable[[Any], Any]] = {
    "iqm": lambda s: iqm(s.reshape(*s.shape[:-2], -1), axis=-1),
    "mean": lambda s: np.mean(np.mean(s, axis=-1), axis=-1),
    "median": lambda s: np.median(np.mean(s, axis=-1), axis=-1),
    "optimality_gap": lambda s: 1.0 - np.mean(np.minimum(s, 1.0), axis=(-1, -2)),
}


def _bootstrap(
    samples: tuple[Any, ...], statistic: Callable[..., Any], resamples: int, seed: int
) -> Any:
    return stats.bootstrap(
        samples,
        statistic,
        n_resamples=resamples,
        batch=BATCH,
        confidence_level=CONFIDENCE,
        method="percentile",
        vectorized=True,
        rng=np.random.default_rng(seed),
    )


def _resamples(resamples: int) -> int:
    if isinstance(resamples, bool) or not isinstance(resamples, int) or resamples < 100:
        raise InputError(f"resamples must be an integer >= 100, got {resamples!r}")
    return resamples


def aggregate_estimates(
    scores: Any, *, resamples: int = STRATIFIED_RESAMPLES, seed: int = 0
) -> dict[str, Estimate]:
    """IQM, mean, median and optimality gap of a (runs, tasks) matrix, each with its 95 %
    stratified-bootstrap percentile interval (None for one run or no spread).

    One bootstrap serves the four (the same resamples), ``seed`` fixes its generator.
    """
    x = _matrix(scores)
    _resamples(resamples)
    stacked = x.T[None]  # (1, tasks, runs)
    points = {name: float(np.squeeze(f(stacked))) for name, f in AGGREGATES.items()}
    if x.shape[0] < 2 or np.ptp(x) == 0.0:
        return {name: (p, None) for name, p in points.items()}

    def statistic(*columns: Any, axis: int = -1) -> Any:
        s = _by_task(columns, axis)
        return np.stack([f(s) for f in AGGREGATES.values()])

    ci = _bootstrap(tuple(x.T), statistic, resamples, seed).confidence_interval
    return {
        name: (points[name], (float(ci.low[i]), float(ci.high[i])))
        for i, name in enumerate(AGGREGATES)
    }


def improvement_estimate(
    x: Any, y: Any, *, resamples: int = STRATIFIED_RESAMPLES, seed: int = 0
) -> Estimate:
    """P(X > Y) (:func:`probability_of_improvement`) and its 95 % interval: each task's
    runs of X and of Y are resampled, independently (a side with one run, a deterministic
    controller, is held fixed). None: neither has two runs."""
    a, b = _matrix(x, "x"), _matrix(y, "y")
    point = probability_of_improvement(a, b)
    _resamples(resamples)
    if max(a.shape[0], b.shape[0]) < 2 or np.ptp(np.concatenate([a.ravel(), b.ravel()])) == 0:
        return point, None
    tasks = a.shape[1]
    if min(a.shape[0], b.shape[0]) == 1:
        # One run (a deterministic controller) has nothing to resample: held fixed.
        moving, fixed = (a, b) if a.shape[0] > 1 else (b, a)
        sign = 1.0 if moving is a else -1.0
        still = fixed.T  # (tasks, 1)

        def one_sided(*columns: Any, axis: int = -1) -> Any:
            s = _by_task(columns, axis)
            p = _improvement(s, np.broadcast_to(still, (*s.shape[:-1], 1)))
            return p if sign > 0 else 1.0 - p

        ci = _bootstrap(tuple(moving.T), one_sided, resamples, seed).confidence_interval
        return point, (float(ci.low), float(ci.high))

    def statistic(*columns: Any, axis: int = -1) -> Any:
        return _improvement(_by_task(columns[:tasks], axis), _by_task(columns[tasks:], axis))

    ci = _bootstrap((*a.T, *b.T), statistic, resamples, seed).confidence_interval
    return point, (float(ci.low), float(ci.high))


def profile_estimates(
    scores: Any, taus: Any, *, resamples: int = STRATIFIED_RESAMPLES, seed: int = 0
) -> tuple[NDArray[np.float64], NDArray[np.float64] | None]:
    """The performance profile at ``taus`` and its 95 % band, (2, len(taus)) (None for
    one run or no spread)."""
    x = _matrix(scores)
    t = np.asarray(taus, dtype=float)
    profile = score_profile(x, t)
    _resamples(resamples)
    if x.shape[0] < 2 or np.ptp(x) == 0.0:
        return profile, None

    def statistic(*columns: Any, axis: int = -1) -> Any:
        pooled = _pooled(columns, axis)
        return np.mean(pooled[..., None, :] > t[:, None], axis=-1).T

    ci = _bootstrap(tuple(x.T), statistic, resamples, seed).confidence_interval
    return profile, np.stack([np.asarray(ci.low).ravel(), np.asarray(ci.high).ravel()])


def format_estimate(estimate: Estimate, digits: int = 2) -> str:
    """``"0.91 [0.88, 0.93]"`` (two decimals: the third is resampling noise)."""
    point, ci = estimate
    text = f"{point:.{digits}f}"
    return text if ci is None else f"{text} [{ci[0]:.{digits}f}, {ci[1]:.{digits}f}]"
