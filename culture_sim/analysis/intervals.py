"""The mean of a sample with its 95 % interval: Student's t for few runs, a BCa bootstrap beyond.

:func:`mean_interval` (one sample) and :func:`mean_intervals` (samples of equal size in one
bootstrap call) give ``summary.csv``'s intervals; :func:`bootstrap` is the one seeded call of
:func:`scipy.stats.bootstrap` that the comparisons share.

Examples:
    >>> est = mean_interval([0.9, 1.0, 1.0, 1.0], bounds=(0.0, 1.0))
    >>> est.n, est.mean, est.high <= 1.0
    (4, 0.975, True)
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np
from scipy import stats

from ..figures.study import mean_ci

__all__ = [
    "Estimate",
    "mean_interval",
    "mean_intervals",
    "bootstrap",
    "mean_stat",
    "N_RESAMPLES",
    "SEED",
    "MIN_BOOTSTRAP_RUNS",
]

INF = math.inf
#: Bootstrap resamples of each interval.
N_RESAMPLES = 2000
#: The seed of every bootstrap (intervals, comparisons, SALib's intervals) unless ``--seed``.
SEED = 2004
#: From this many runs a point's interval is a BCa bootstrap, below it Student's t: in
#: simulations (normal, skewed and bounded measures) BCa covers less than t below 20 runs (by
#: 5-13 points at 5 runs), and about as much from 20 on (docs/designs.md).
MIN_BOOTSTRAP_RUNS = 20


@dataclass(frozen=True)
class Estimate:
    """The mean of a sample with its interval (``low, high``: NaN for one value).

    ``method``: ``t`` (Student), ``bca`` (bootstrap) or ``none``.
    """

    n: int
    mean: float
    sd: float
    median: float
    low: float
    high: float
    method: str = "none"


def _clip(v: float, bounds) -> float:
    return float(min(max(v, bounds[0]), bounds[1])) if not math.isnan(v) else v


def mean_interval(
    values,
    bounds=(-INF, INF),
    level: float = 0.95,
    n_resamples: int = N_RESAMPLES,
    seed: int = SEED,
) -> Estimate:
    """The mean of ``values`` (NaNs left out) and its interval inside ``bounds``.

    Below :data:`MIN_BOOTSTRAP_RUNS` values, Student's t: ``mean +- t sd / sqrt(n)`` with
    :func:`scipy.stats.t.ppf`, clipped to ``bounds``; a bootstrap of so few values is too
    narrow (with two values its interval is their range). From there on, a BCa bootstrap
    (:func:`scipy.stats.bootstrap`, ``n_resamples``, seeded by ``seed``): made of means of
    resamples, it stays between the smallest and largest value and follows a skewed
    measure; clipped to ``bounds`` all the same. Where BCa is undefined, Student's t.
    """
    return mean_intervals([values], bounds, level, n_resamples, seed)[0]


def mean_intervals(
    samples,
    bounds=(-INF, INF),
    level: float = 0.95,
    n_resamples: int = N_RESAMPLES,
    seed: int = SEED,
) -> list[Estimate]:
    """:func:`mean_interval` of each sample, samples of equal size bootstrapped in one call.

    :func:`scipy.stats.bootstrap` takes a 2-d array and resamples each row along the last
    axis, so the points of a design (usually all with the same number of runs) cost one call
    per measure rather than one per point. The interval of a row is the same as alone.
    """
    nan = float("nan")
    clean = []
    for values in samples:
        x = np.asarray(values, dtype=float)
        clean.append(x[~np.isnan(x)])
    out: list[Estimate | None] = [None] * len(clean)
    by_size: dict[int, list[int]] = {}
    for k, x in enumerate(clean):
        n = int(x.size)
        if n == 0:
            out[k] = Estimate(0, nan, nan, nan, nan, nan, "none")
        elif n == 1:
            out[k] = Estimate(1, float(x[0]), nan, float(x[0]), nan, nan, "none")
        elif n < MIN_BOOTSTRAP_RUNS or np.ptp(x) == 0:
            out[k] = _t_estimate(x, bounds, level)
        else:
            by_size.setdefault(n, []).append(k)
    for rows in by_size.values():
        data = np.vstack([clean[k] for k in rows])
        low, high = bootstrap((data,), mean_stat, level, n_resamples, seed)
        for k, lo, hi in zip(rows, low, high, strict=True):
            x = clean[k]
            if math.isnan(lo) or math.isnan(hi):  # BCa undefined (e.g. one value differs)
                out[k] = _t_estimate(x, bounds, level)
                continue
            out[k] = Estimate(
                int(x.size),
                float(x.mean()),
                float(x.std(ddof=1)),
                float(np.median(x)),
                _clip(float(lo), bounds),
                _clip(float(hi), bounds),
                "bca",
            )
    return out


def _t_estimate(x: np.ndarray, bounds, level: float) -> Estimate:
    """Student's t interval of ``x`` (two values or more), clipped to ``bounds``."""
    mean, low, high = mean_ci(x, level, bounds)
    return Estimate(int(x.size), mean, float(x.std(ddof=1)), float(np.median(x)), low, high, "t")


def mean_stat(x, axis=-1):
    """The mean along ``axis``: the statistic of a one-sample :func:`bootstrap`."""
    return np.mean(x, axis=axis)


def bootstrap(data, statistic, level, n_resamples, seed) -> tuple:
    """BCa bootstrap interval(s) of ``statistic`` along the last axis (NaN where undefined).

    :func:`scipy.stats.bootstrap`, vectorised, seeded by ``seed``; its warnings on
    degenerate rows are silenced (their interval is NaN). One sample of one row or a
    statistic of several samples gives ``(low, high)`` as floats, a 2-d sample arrays.
    """
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore")  # degenerate BCa rows: NaN
        res = stats.bootstrap(
            data,
            statistic,
            confidence_level=level,
            n_resamples=n_resamples,
            method="BCa",
            vectorized=True,
            axis=-1,
            rng=np.random.default_rng(seed),
        )
    low, high = np.asarray(res.confidence_interval.low), np.asarray(res.confidence_interval.high)
    if low.ndim == 0:
        return float(low), float(high)
    return low, high
