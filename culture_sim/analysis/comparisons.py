"""``comparisons.csv``: pairs of points compared on each measure.

:func:`compare` gives the difference of two points' means with its 95 % interval by the rule of
``summary.csv`` (Welch's t below :data:`~culture_sim.analysis.intervals.MIN_BOOTSTRAP_RUNS`
runs, a BCa bootstrap from there on), the Mann-Whitney U test and Cliff's delta; points whose
runs share seeds replicate by replicate are compared paired (:func:`seed_pairs`: Student's t or
BCa of the per-replicate differences, Wilcoxon's signed-rank test). :func:`holm` corrects the
p-values of a measure's pairs; :func:`comparisons_table` makes the table.

Examples:
    >>> c = compare([1.0, 2.0, 3.0], [2.0, 3.0, 4.0])
    >>> c.difference, c.method, c.test
    (-1.0, 'welch', 'mann-whitney')
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy import stats

from ..figures.study import mean_ci
from .folder import Folder
from .intervals import MIN_BOOTSTRAP_RUNS, N_RESAMPLES, SEED, bootstrap, mean_stat

__all__ = [
    "Comparison",
    "compare",
    "comparisons_table",
    "holm",
    "seed_pairs",
    "welch_interval",
    "MAX_ALL_PAIRS",
    "COMPARISON_COLUMNS",
]

#: Every pair of points is compared up to this many points (else each against the first).
MAX_ALL_PAIRS = 12
#: The columns of ``comparisons.csv``.
COMPARISON_COLUMNS = [
    "measure",
    "point_a",
    "label_a",
    "point_b",
    "label_b",
    "n_a",
    "n_b",
    "mean_a",
    "mean_b",
    "difference",
    "ci_low",
    "ci_high",
    "u",
    "p_value",
    "p_holm",
    "cliffs_delta",
    "ci_method",
    "paired",
    "test",
]
#: The columns of ``comparisons.csv`` that hold a field of :class:`Comparison` of another name.
_RENAMED = {"low": "ci_low", "high": "ci_high", "method": "ci_method"}


@dataclass(frozen=True)
class Comparison:
    """Point a against point b on one measure (``difference = mean(a) - mean(b)``).

    ``method``: how ``low, high`` was made: ``welch`` (Welch's t), ``paired_t`` (Student's t
    of the per-replicate differences), ``bca`` (a BCa bootstrap) or ``none``. ``paired``: the
    runs were paired by seed; ``test``: ``mann-whitney`` (independent samples) or
    ``wilcoxon`` (signed-rank test of the per-replicate differences), whose p-value is
    ``p_value``. ``u`` and ``cliffs_delta`` always compare the two samples as sets (Mann-Whitney
    U and its effect size).
    """

    n_a: int
    n_b: int
    mean_a: float
    mean_b: float
    difference: float
    low: float
    high: float
    u: float
    p_value: float
    cliffs_delta: float
    method: str = "none"
    paired: bool = False
    test: str = "mann-whitney"


def compare(
    a,
    b,
    level: float = 0.95,
    n_resamples: int = N_RESAMPLES,
    seed: int = SEED,
    paired: bool = False,
) -> Comparison:
    """Difference of means with its interval, a two-sided test and Cliff's delta.

    Independent samples (``paired=False``): below :data:`MIN_BOOTSTRAP_RUNS` runs in the
    smaller sample, Welch's t interval (unequal variances, Welch-Satterthwaite degrees of
    freedom), from there on a BCa bootstrap of the difference of means (each sample resampled
    on its own); the Mann-Whitney U test. Paired samples (``paired=True``: ``a[k]`` and
    ``b[k]`` ran with the same seed; pairs with a NaN left out): the differences
    ``d = a - b``, with Student's t interval of their mean below :data:`MIN_BOOTSTRAP_RUNS`
    pairs, a BCa bootstrap of it (pairs resampled) from there on, and Wilcoxon's signed-rank
    test of ``d``. This is the rule of :func:`~culture_sim.analysis.intervals.mean_interval`:
    a bootstrap of fewer runs is too narrow (with two runs its interval is the range of the
    resampled means), and where BCa is undefined the t interval stands in.

    ``cliffs_delta = 2 U / (n_a n_b) - 1 = P(a > b) - P(a < b)`` (ties count half), in
    ``[-1, 1]``. Samples of fewer than two values give NaN intervals and tests.
    """
    x, y = _values(a, b, paired)
    nan = float("nan")
    test = "wilcoxon" if paired else "mann-whitney"
    ma = float(x.mean()) if x.size else nan
    mb = float(y.mean()) if y.size else nan
    if x.size < 2 or y.size < 2:
        return Comparison(
            int(x.size), int(y.size), ma, mb, ma - mb, nan, nan, nan, nan, nan, "none", paired, test
        )
    few = min(x.size, y.size) < MIN_BOOTSTRAP_RUNS
    if paired:
        difference = float((x - y).mean())
        low, high, method = _paired_interval(x - y, few, level, n_resamples, seed)
    else:
        difference = ma - mb
        low, high, method = _difference_interval(x, y, few, level, n_resamples, seed)
    u, p = _tests(x, y, paired)
    delta = 2 * u / (x.size * y.size) - 1
    return Comparison(
        int(x.size), int(y.size), ma, mb, difference, low, high, u, p, delta, method, paired, test
    )


def _values(a, b, paired: bool) -> tuple[np.ndarray, np.ndarray]:
    """The two samples as floats without NaNs (paired: the pairs without one)."""
    x = np.asarray(a, dtype=float)
    y = np.asarray(b, dtype=float)
    if paired:
        keep = ~(np.isnan(x) | np.isnan(y))
        return x[keep], y[keep]
    return x[~np.isnan(x)], y[~np.isnan(y)]


def _tests(x: np.ndarray, y: np.ndarray, paired: bool) -> tuple[float, float]:
    """``(u, p)``: Mann-Whitney's U, and the p-value of the comparison's test."""
    if np.ptp(np.concatenate([x, y])) == 0:  # every value equal: no difference at all
        u, p = x.size * y.size / 2, 1.0
    else:
        mw = stats.mannwhitneyu(x, y, alternative="two-sided")
        u, p = float(mw.statistic), float(mw.pvalue)
    if paired:  # every pair equal: no difference at all
        d = x - y
        p = float(stats.wilcoxon(d, alternative="two-sided").pvalue) if d.any() else 1.0
    return u, p


def _difference_stat(x, y, axis=-1):
    return np.mean(x, axis=axis) - np.mean(y, axis=axis)


def _difference_interval(x, y, few: bool, level, n_resamples, seed) -> tuple:
    """``(low, high, method)`` of ``mean(x) - mean(y)``, independent samples."""
    if not few:
        low, high = bootstrap((x, y), _difference_stat, level, n_resamples, seed)
        if not (math.isnan(low) or math.isnan(high)):
            return float(low), float(high), "bca"
    return (*welch_interval(x, y, level), "welch")


def _paired_interval(d, few: bool, level, n_resamples, seed) -> tuple:
    """``(low, high, method)`` of the mean of the per-replicate differences ``d``."""
    if not few and np.ptp(d) > 0:
        low, high = bootstrap((d,), mean_stat, level, n_resamples, seed)
        if not (math.isnan(low) or math.isnan(high)):
            return float(low), float(high), "bca"
    _, low, high = mean_ci(d, level)
    return float(low), float(high), "paired_t"


def welch_interval(x, y, level: float = 0.95) -> tuple[float, float]:
    """Welch's t interval of ``mean(x) - mean(y)`` (two values or more in each).

    ``se = sqrt(s_x^2 / n_x + s_y^2 / n_y)`` with Welch-Satterthwaite's degrees of freedom
    ``se^4 / ((s_x^2/n_x)^2 / (n_x - 1) + (s_y^2/n_y)^2 / (n_y - 1))``; both samples constant:
    the point itself.
    """
    vx, vy = float(np.var(x, ddof=1)) / len(x), float(np.var(y, ddof=1)) / len(y)
    diff = float(np.mean(x) - np.mean(y))
    se2 = vx + vy
    if se2 == 0:
        return diff, diff
    df = se2 * se2 / (vx * vx / (len(x) - 1) + vy * vy / (len(y) - 1))
    half = float(stats.t.ppf(0.5 + level / 2, df)) * math.sqrt(se2)
    return diff - half, diff + half


def holm(p_values) -> np.ndarray:
    """Holm's step-down adjusted p-values (NaNs stay NaN and are not counted)."""
    p = np.asarray(p_values, dtype=float)
    out = np.full(p.shape, np.nan)
    ok = np.flatnonzero(~np.isnan(p))
    m = ok.size
    if not m:
        return out
    order = ok[np.argsort(p[ok], kind="stable")]
    adjusted = np.minimum(1.0, np.maximum.accumulate(p[order] * (m - np.arange(m))))
    out[order] = adjusted
    return out


def comparisons_table(
    folder: Folder, measures: Sequence[str], drawn: bool = False, seed: int = SEED
):
    """``comparisons.csv``: pairs of points with two runs or more, per measure.

    ``drawn``: the points were drawn by a design (not a grid); pairs of drawn points are not
    compared (the table keeps its header): their effects are the design's indices.
    """
    labels = dict(zip(folder.points["point_id"], folder.points["label"], strict=True))
    groups = dict(tuple(folder.runs.groupby("point_id", sort=True)))
    pairs = [] if drawn else _pairs(folder, groups)
    aligned = {(a, b): seed_pairs(groups[a], groups[b]) for a, b in pairs}
    rows = []
    for m in measures:
        block = []
        for a, b in pairs:
            if aligned[a, b] is not None:
                ra, rb = aligned[a, b]
                c = compare(ra[m].to_numpy(float), rb[m].to_numpy(float), seed=seed, paired=True)
            else:
                c = compare(groups[a][m].to_numpy(float), groups[b][m].to_numpy(float), seed=seed)
            fields = {_RENAMED.get(k, k): v for k, v in vars(c).items()}
            ends = {"point_a": int(a), "label_a": labels[a], "point_b": int(b)}
            block.append({"measure": m, **ends, "label_b": labels[b], **fields})
        for r, p in zip(block, holm([r["p_value"] for r in block]), strict=True):
            r["p_holm"] = p
        rows += block
    return pd.DataFrame(rows, columns=COMPARISON_COLUMNS)


def _pairs(folder: Folder, groups: dict) -> list[tuple]:
    """The pairs of points with two runs or more: every pair, or each against the first."""
    pids = [p for p in folder.points["point_id"] if p in groups and len(groups[p]) >= 2]
    if len(pids) <= MAX_ALL_PAIRS:
        return [(a, b) for i, a in enumerate(pids) for b in pids[i + 1 :]]
    return [(pids[0], b) for b in pids[1:]]


def seed_pairs(a, b):
    """The runs of two points paired by seed, ``(runs of a, runs of b)`` row by row, or ``None``.

    Paired when each point's runs have distinct seeds and the seeds of one point's runs are
    all among the other's, at least two (common random numbers: replicate ``r`` of every
    point ran with the same seed; a point that lost runs keeps the pairs it has). Otherwise
    the runs are independent samples.
    """
    if "seed" not in a or "seed" not in b:
        return None
    sa, sb = a["seed"], b["seed"]
    if sa.duplicated().any() or sb.duplicated().any():
        return None
    common = sa[sa.isin(set(sb))]
    if len(common) < 2 or len(common) != min(len(sa), len(sb)):
        return None
    ra = a.set_index("seed").loc[common.to_numpy()]
    rb = b.set_index("seed").loc[common.to_numpy()]
    return ra, rb
