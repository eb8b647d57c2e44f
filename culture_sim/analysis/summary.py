"""Statistics of a results folder: ``culture-sim analyse RESULTS [--measure M ...]``.

From the folder alone (its tables and ``manifest.json``) :func:`analyse` writes:

``summary.csv``
    point x measure: ``n, mean, sd, median, ci_low, ci_high, ci_method``; the 95 % interval of
    the mean is Student's t (``ci_method`` ``t``) below :data:`MIN_BOOTSTRAP_RUNS` runs, a BCa
    bootstrap (``bca``, :func:`scipy.stats.bootstrap`) from there on, none for one run
    (``none``), always inside the measure's bounds.
``comparisons.csv``
    pairs of points on each measure: the difference of the means with its 95 % interval by
    the rule of ``summary.csv`` (``ci_method``: Welch's t below :data:`MIN_BOOTSTRAP_RUNS`
    runs, a BCa bootstrap from there on), the Mann-Whitney U test (two-sided) with Holm's
    correction over the measure's pairs, and Cliff's delta (``P(a > b) - P(a < b)``) as the
    effect size. Two points whose runs share seeds replicate by replicate (common random
    numbers: the points of a design) are compared paired (``paired``, :func:`seed_pairs`):
    Student's t interval (``paired_t``) or BCa of the mean per-replicate difference, and
    Wilcoxon's signed-rank test of those differences (``test``). Every pair when at most
    :data:`MAX_ALL_PAIRS` points have two runs or more, else each point against the first;
    points drawn by a design (not a grid) are not compared pairwise (header only).
``sensitivity.csv``
    Sobol designs: first-order and total indices ``S1, ST`` with their 95 % intervals; Morris
    designs: ``mu_star`` (with its interval), ``mu`` and ``sigma`` of the elementary effects,
    per parameter and measure (SALib), as estimated (nothing clipped), with a ``warning`` naming
    what cannot be right. Run results are averaged over replicates per point.
``report.md`` and ``figures/analysis_*.png``
    the design, the summary table, the largest effects and their figures.

Measures are per run (:data:`MEASURES`): the run-level columns of ``runs.csv`` and, from
``exposures.csv``, the imitators' error and library size in their last learning exposure.

Every resampling is seeded (:data:`SEED`, or ``--seed``): the same folder gives the same bytes.

Examples:
    >>> est = mean_interval([0.9, 1.0, 1.0, 1.0], bounds=(0.0, 1.0))
    >>> est.n, est.mean, est.high <= 1.0
    (4, 0.975, True)
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..figures.study import mean_ci

__all__ = [
    "Measure",
    "MEASURES",
    "Estimate",
    "Comparison",
    "AnalysisError",
    "mean_interval",
    "mean_intervals",
    "compare",
    "seed_pairs",
    "welch_interval",
    "holm",
    "run_measures",
    "sensitivity",
    "MAX_ALL_PAIRS",
    "MIN_BOOTSTRAP_RUNS",
    "MIN_SOBOL_SAMPLES",
    "MIN_MORRIS_TRAJECTORIES",
    "SEED",
]

INF = math.inf
#: Every pair of points is compared up to this many points (else each against the first).
MAX_ALL_PAIRS = 12
#: Bootstrap resamples of each interval.
N_RESAMPLES = 2000
#: The seed of every bootstrap (intervals, comparisons, SALib's intervals) unless ``--seed``.
SEED = 2004
#: From this many runs a point's interval is a BCa bootstrap, below it Student's t: in
#: simulations (normal, skewed and bounded measures) BCa covers less than t below 20 runs (by
#: 5-13 points at 5 runs), and about as much from 20 on (docs/designs.md).
MIN_BOOTSTRAP_RUNS = 20
#: Base samples below which a Sobol design's indices are flagged: SALib's 95 % intervals of
#: the Ishigami function's S1 cover 87-89 % below 64 samples, 95 % or more from 64 on
#: (docs/designs.md).
MIN_SOBOL_SAMPLES = 64
#: Trajectories below which a Morris design's effects are flagged.
MIN_MORRIS_TRAJECTORIES = 10
#: A measure at one of its bounds in more than this share of the runs is named in the report.
SATURATED_SHARE = 0.5
#: Points shown in the report's tables and the interval figures (the rest: summary.csv).
MAX_SHOWN = 30


class AnalysisError(ValueError):
    """A folder or measure that cannot be analysed (the command line exits with code 2)."""


@dataclass(frozen=True)
class Measure:
    """A per-run measure.

    Attributes:
        name: Its name (a ``runs.csv`` column, or derived from ``exposures.csv``).
        bounds: The values it can take (intervals are kept inside).
        meaning: One line for the report.
    """

    name: str
    bounds: tuple[float, float]
    meaning: str


#: Known measures (any other numeric ``runs.csv`` column is analysed too, unbounded).
MEASURES: dict[str, Measure] = {
    m.name: m
    for m in (
        Measure("final_error", (0, INF), "mean error of the imitators in their last exposure"),
        Measure("library_size", (0, INF), "mean library keys of the imitators at the end"),
        Measure(
            "final_shape_disparity_to_origin",
            (0, 1),
            "mean shape disparity of the imitators' last behaviour to the origin's",
        ),
        Measure(
            "final_action_identity_to_origin",
            (0, 1),
            "mean share of the imitators' last actions equal to the origin's",
        ),
        Measure("converged_tick", (0, INF), "first tick from which every imitator is periodic"),
        Measure("traditions", (0, INF), "behaviour classes among the imitators at the end"),
        Measure("diversity_shannon", (0, INF), "Shannon index of the classes"),
        Measure("diversity_simpson", (0, 1), "Gini-Simpson index of the classes"),
        Measure("consensus", (0, 1), "share of the agents in the largest class"),
        Measure("majority_share", (0, 1), "share of the imitators in the majority class"),
        Measure("spread_share", (0, 1), "share of the imitators reached by the tradition"),
        Measure("acquisition_distance_rho", (-1, 1), "rank correlation of distance and time"),
        Measure("stable_tick", (0, INF), "first tick from which every imitator stays periodic"),
        Measure("consensus_tick", (0, INF), "first tick from which the agents agree"),
        Measure(
            "t50",
            (0, INF),
            "first exposure at which at least half of the imitators perform the behaviour "
            "(of those a demonstrator reaches; the share now, not cumulative)",
        ),
        Measure(
            "t50_acquired",
            (0, INF),
            "first exposure by which at least half of the reachable imitators have acquired "
            "the behaviour at least once (cumulative)",
        ),
        Measure(
            "spread_radius", (0, INF), "largest distance of an imitator that acquired a tradition"
        ),
    )
}
#: Why a measure is empty in a run (the report says it when some runs have no value).
WHY_MISSING = {
    "t50": "the share of imitators performing a seeded behaviour never reached one half",
    "t50_acquired": "fewer than half of the reachable imitators ever acquired it",
    "converged_tick": "not every imitator became periodic within the run",
    "stable_tick": "not every imitator stayed periodic within the run",
    "consensus_tick": "the imitators did not come to agree within the run",
    "spread_radius": "no imitator acquired a seeded behaviour",
    "acquisition_distance_rho": "too few acquisitions, or all at one distance or time",
    "spread_share": "no imitator is reached by a demonstrator",
}
#: Times in exposures that are empty when the event never happened: for sensitivity indices
#: (a value at every point) an empty one counts as the run's length in exposures (censored).
CENSORED_AT_RUN_LENGTH = ("t50", "t50_acquired")
#: runs.csv columns that are not measures.
_NOT_MEASURES = {"run_id", "replicate", "seed", "point_id", "wall_s", "n_agents", "n_edges"}
#: exposures.csv columns behind the derived measures.
_FROM_EXPOSURES = {
    "final_error": "error",
    "library_size": "library_keys",
    "final_shape_disparity_to_origin": "shape_disparity_to_origin",
    "final_action_identity_to_origin": "action_identity_to_origin",
}


# --- intervals and tests --------------------------------------------------------------------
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
        low, high = _bootstrap((data,), _mean_stat, level, n_resamples, seed, fallback=False)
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


def _mean_stat(x, axis=-1):
    return np.mean(x, axis=axis)


def _difference_stat(x, y, axis=-1):
    return np.mean(x, axis=axis) - np.mean(y, axis=axis)


def _bootstrap(data, statistic, level, n_resamples, seed, fallback: bool = True) -> tuple:
    """Bootstrap interval(s) along the last axis: BCa, else percentiles (or NaN).

    Where BCa is undefined, percentile intervals with ``fallback``, NaN without.
    """
    from scipy import stats

    def run(method):
        with warnings.catch_warnings(), np.errstate(all="ignore"):
            warnings.simplefilter("ignore")  # degenerate BCa rows: percentiles below
            res = stats.bootstrap(
                data,
                statistic,
                confidence_level=level,
                n_resamples=n_resamples,
                method=method,
                vectorized=True,
                axis=-1,
                rng=np.random.default_rng(seed),
            )
        return np.asarray(res.confidence_interval.low), np.asarray(res.confidence_interval.high)

    low, high = run("BCa")
    bad = np.isnan(low) | np.isnan(high)
    if bad.any() and fallback:
        plow, phigh = run("percentile")
        low, high = np.where(bad, plow, low), np.where(bad, phigh, high)
    if low.ndim == 0:
        return float(low), float(high)
    return low, high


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
    test of ``d``. This is the rule of :func:`mean_interval`: a bootstrap of fewer runs is too
    narrow (with two runs its interval is the range of the resampled means), and where BCa is
    undefined the t interval stands in.

    ``cliffs_delta = 2 U / (n_a n_b) - 1 = P(a > b) - P(a < b)`` (ties count half), in
    ``[-1, 1]``. Samples of fewer than two values give NaN intervals and tests.
    """
    from scipy import stats

    x = np.asarray(a, dtype=float)
    y = np.asarray(b, dtype=float)
    if paired:
        keep = ~(np.isnan(x) | np.isnan(y))
        x, y = x[keep], y[keep]
    else:
        x, y = x[~np.isnan(x)], y[~np.isnan(y)]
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
        d = x - y
        difference = float(d.mean())
        low, high, method = _paired_interval(d, few, level, n_resamples, seed)
    else:
        difference = ma - mb
        low, high, method = _difference_interval(x, y, few, level, n_resamples, seed)
    if np.ptp(np.concatenate([x, y])) == 0:  # every value equal: no difference at all
        u, p = x.size * y.size / 2, 1.0
    else:
        mw = stats.mannwhitneyu(x, y, alternative="two-sided")
        u, p = float(mw.statistic), float(mw.pvalue)
    if paired:  # every pair equal: no difference at all
        p = float(stats.wilcoxon(d, alternative="two-sided").pvalue) if d.any() else 1.0
    delta = 2 * u / (x.size * y.size) - 1
    return Comparison(
        int(x.size), int(y.size), ma, mb, difference, low, high, u, p, delta, method, paired, test
    )


def _difference_interval(x, y, few: bool, level, n_resamples, seed) -> tuple:
    """``(low, high, method)`` of ``mean(x) - mean(y)``, independent samples."""
    if not few:
        low, high = _bootstrap((x, y), _difference_stat, level, n_resamples, seed, fallback=False)
        if not (math.isnan(low) or math.isnan(high)):
            return float(low), float(high), "bca"
    return (*welch_interval(x, y, level), "welch")


def _paired_interval(d, few: bool, level, n_resamples, seed) -> tuple:
    """``(low, high, method)`` of the mean of the per-replicate differences ``d``."""
    if not few and np.ptp(d) > 0:
        low, high = _bootstrap((d,), _mean_stat, level, n_resamples, seed, fallback=False)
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
    from scipy import stats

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


# --- the folder -----------------------------------------------------------------------------
@dataclass
class Folder:
    """What :func:`analyse` reads from a results folder.

    Attributes:
        path: The folder.
        runs: One row per completed run: ``run_id, point_id, replicate``, ``seed`` (where
            ``runs.csv`` has it) and every measure.
        points: ``points.csv`` (``point_id, label`` and the parameters).
        parameters: The swept and designed paths.
        content: The resolved scenario from the manifest (``None`` if missing).
        failed: Runs that failed (left out).
        state: Why the folder is not a finished sweep (``None`` if it is).
        shared_seeds: Whether runs of different points share seeds (common random numbers).
        agents: Each run's ``n_agents`` (``None`` if ``runs.csv`` has no such column).
    """

    path: Path
    runs: object
    points: object
    parameters: list[str]
    content: dict | None
    failed: int
    state: str | None = None
    shared_seeds: bool = False
    agents: object = None


def _learning_exposures(content: dict | None) -> int | None:
    return int(content["exposures"]) if content and "exposures" in content else None


def run_measures(path: str | Path) -> Folder:
    """Every per-run measure of a results folder (completed runs only).

    Raises:
        AnalysisError: Not a results folder (no runs table).
    """
    import pandas as pd

    folder = Path(path)
    runs, content, failed, state = _completed_runs(folder)
    try:
        points = _read_table(folder, "points")
    except FileNotFoundError:
        points = None
    swept_cols = _swept_columns(runs)
    if "point_id" not in runs or runs["point_id"].isna().all():
        keys = runs[swept_cols].astype(str).agg("|".join, axis=1) if swept_cols else None
        codes = pd.factorize(keys)[0] if keys is not None else np.zeros(len(runs), int)
        runs = runs.assign(point_id=codes)
    if points is None:
        from ..scenario.design import point_labels

        first = runs.drop_duplicates("point_id").sort_values("point_id")
        points = pd.DataFrame(
            {
                "point_id": first["point_id"].to_numpy(),
                "label": point_labels(
                    [
                        dict(zip(swept_cols, vals, strict=True))
                        for vals in first[swept_cols].itertuples(index=False, name=None)
                    ]
                ),
                **{c: first[c].to_numpy() for c in swept_cols},
            }
        )
    parameters = [c for c in points.columns if c not in ("point_id", "label")]
    keep = ["run_id", "point_id", "replicate"] + (["seed"] if "seed" in runs else [])
    numeric = [
        c
        for c in runs.columns
        if c not in _NOT_MEASURES
        and c not in swept_cols
        and c not in ("status", "message")
        and pd.api.types.is_numeric_dtype(runs[c])
    ]
    table = runs[keep + numeric].copy()
    _check_finite(folder, "runs", table, numeric)
    derived = _exposure_measures(folder, content)
    if derived is not None:
        table = table.merge(derived, on="run_id", how="left")
    shared = "seed" in runs and bool((runs.groupby("seed")["point_id"].nunique() > 1).any())
    agents = runs["n_agents"].to_numpy(float) if "n_agents" in runs else None
    table = table.reset_index(drop=True)
    return Folder(folder, table, points, parameters, content, failed, state, shared, agents)


def _completed_runs(folder: Path) -> tuple:
    """``(runs, content, failed, state)``: the completed runs of ``runs.csv``, checked.

    ``content``: the manifest's resolved scenario; ``failed``: how many runs did not
    complete; ``state``: why the folder is not a finished sweep (``None`` if it is).

    Raises:
        AnalysisError: No runs table, or no completed run in it.
    """
    from ..batch.manifest import incomplete, read_manifest

    try:
        runs = _read_table(folder, "runs")
    except FileNotFoundError:
        raise AnalysisError(
            f"{folder}: expected a results folder with runs.csv (written by culture-sim run)"
        ) from None
    _check_run_ids(folder, runs)
    manifest = read_manifest(folder)
    content = ((manifest or {}).get("scenario") or {}).get("content")
    state = incomplete(manifest, len(runs))
    failed = int((runs["status"] != "ok").sum()) if "status" in runs else 0
    if "status" in runs:
        runs = runs[runs["status"] == "ok"]
    if runs.empty or "run_id" not in runs:
        raise AnalysisError(f"{folder}: runs.csv holds no completed run: nothing to analyse")
    return runs, content, failed, state


def _check_run_ids(folder: Path, runs) -> None:
    """Refuse a runs table whose ``run_id`` is missing or repeated (rows copied by hand)."""
    if "run_id" not in runs:
        raise AnalysisError(f"{folder / 'runs.csv'}: expected a run_id column")
    counts = runs["run_id"].value_counts(sort=False)
    twice = counts[counts > 1]
    if len(twice):
        rid, k = twice.index[0], int(twice.iloc[0])
        raise AnalysisError(
            f"{folder / 'runs.csv'}: run_id {rid} appears {k} times ({len(twice)} run id(s) "
            "repeated); expected one row per run (culture-sim run --resume repairs the tables)"
        )


def _check_finite(folder: Path, table: str, frame, columns) -> None:
    """Refuse infinite values in ``columns`` (an empty cell is a missing value, not these)."""
    import pandas as pd

    for c in columns:
        if not pd.api.types.is_numeric_dtype(frame[c]):
            continue
        values = frame[c].to_numpy(float)
        bad = np.isinf(values)
        if bad.any():
            k = int(np.flatnonzero(bad)[0])
            raise AnalysisError(
                f"{folder / (table + '.csv')}: column {c}, run_id {frame['run_id'].iloc[k]}: "
                f"expected a finite number or an empty cell, got {values[k]}"
            )


def _swept_columns(runs) -> list[str]:
    cols = list(runs.columns)
    try:
        start = cols.index("point_id") + 1 if "point_id" in cols else cols.index("seed") + 1
        return cols[start : cols.index("status")]
    except ValueError:
        return []


def _read_table(folder: Path, table: str):
    """:func:`~culture_sim.batch.frames.read_table`, a table that is not one named as such.

    Raises:
        FileNotFoundError: The folder has no such table.
        AnalysisError: The table cannot be read as a table of this tool (garbage, not UTF-8).
    """
    import pandas as pd

    from ..batch.frames import read_table

    try:
        return read_table(folder, table)
    except FileNotFoundError:
        raise
    except (pd.errors.ParserError, UnicodeDecodeError, ValueError, OSError) as e:
        raise AnalysisError(
            f"{folder}: {table} is not a table written by culture-sim run ({type(e).__name__})"
        ) from None


def _exposure_measures(folder: Path, content):
    """The imitators' measures in their last learning exposure, averaged per run."""
    import pandas as pd

    try:
        ex = _read_table(folder, "exposures")
    except FileNotFoundError:
        return None
    ex = ex[ex["role"] == "imitator"]
    e = _learning_exposures(content)
    if e is not None:
        ex = ex[ex["exposure"] < e]  # the generational demonstration exposure is not learning
    if ex.empty:
        return None
    last = ex.groupby(["run_id", "agent"])["exposure"].transform("max")
    ex = ex[ex["exposure"] == last]
    cols = {m: c for m, c in _FROM_EXPOSURES.items() if c in ex and ex[c].notna().any()}
    _check_finite(folder, "exposures", ex, list(cols.values()))
    out = ex.groupby("run_id")[list(cols.values())].mean()
    out.columns = list(cols)
    return out.reset_index() if not out.empty else pd.DataFrame({"run_id": []})


#: The columns of :attr:`Folder.runs` that say which run a row is (the rest are measures).
_RUN_KEYS = ("run_id", "point_id", "replicate", "seed")


def measure_of(name: str) -> Measure:
    return MEASURES.get(name) or Measure(name, (-INF, INF), "a runs.csv column")


def available_measures(folder: Folder) -> list[str]:
    cols = [c for c in folder.runs.columns if c not in _RUN_KEYS]
    known = [m for m in MEASURES if m in cols]
    return known + [c for c in cols if c not in MEASURES]


# --- the tables -----------------------------------------------------------------------------
def summary_table(folder: Folder, measures: Sequence[str], seed: int = SEED):
    """``summary.csv``: one row per point x measure."""
    import pandas as pd

    pids = folder.points["point_id"].tolist()
    labels = folder.points["label"].tolist()
    groups = folder.runs.groupby("point_id", sort=True)
    index = {pid: rows for pid, rows in groups.indices.items()}
    empty = np.array([], dtype=int)
    per_measure = {}
    for m in measures:
        col = folder.runs[m].to_numpy(float)
        samples = [col[index.get(pid, empty)] for pid in pids]
        per_measure[m] = mean_intervals(samples, measure_of(m).bounds, seed=seed)
    rows = []
    for k, pid in enumerate(pids):
        for m in measures:
            est = per_measure[m][k]
            rows.append(
                {
                    "point_id": int(pid),
                    "label": labels[k],
                    "measure": m,
                    "n": est.n,
                    "mean": est.mean,
                    "sd": est.sd,
                    "median": est.median,
                    "ci_low": est.low,
                    "ci_high": est.high,
                    "ci_method": est.method,
                }
            )
    return pd.DataFrame(rows)


def comparisons_table(
    folder: Folder, measures: Sequence[str], drawn: bool = False, seed: int = SEED
):
    """``comparisons.csv``: pairs of points with two runs or more, per measure.

    ``drawn``: the points were drawn by a design (not a grid); pairs of drawn points are not
    compared (the table keeps its header): their effects are the design's indices.
    """
    import pandas as pd

    labels = dict(zip(folder.points["point_id"], folder.points["label"], strict=True))
    groups = dict(tuple(folder.runs.groupby("point_id", sort=True)))
    pids = [p for p in folder.points["point_id"] if p in groups and len(groups[p]) >= 2]
    if drawn:
        pids = []
    if len(pids) <= MAX_ALL_PAIRS:
        pairs = [(a, b) for i, a in enumerate(pids) for b in pids[i + 1 :]]
    else:
        pairs = [(pids[0], b) for b in pids[1:]]
    cols = [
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
    rows = []
    aligned = {(a, b): seed_pairs(groups[a], groups[b]) for a, b in pairs}
    for m in measures:
        block = []
        for a, b in pairs:
            if aligned[a, b] is not None:
                ra, rb = aligned[a, b]
                c = compare(ra[m].to_numpy(float), rb[m].to_numpy(float), seed=seed, paired=True)
            else:
                c = compare(groups[a][m].to_numpy(float), groups[b][m].to_numpy(float), seed=seed)
            block.append(
                {
                    "measure": m,
                    "point_a": int(a),
                    "label_a": labels[a],
                    "point_b": int(b),
                    "label_b": labels[b],
                    "n_a": c.n_a,
                    "n_b": c.n_b,
                    "mean_a": c.mean_a,
                    "mean_b": c.mean_b,
                    "difference": c.difference,
                    "ci_low": c.low,
                    "ci_high": c.high,
                    "u": c.u,
                    "p_value": c.p_value,
                    "cliffs_delta": c.cliffs_delta,
                    "ci_method": c.method,
                    "paired": c.paired,
                    "test": c.test,
                }
            )
        adjusted = holm([r["p_value"] for r in block])
        for r, p in zip(block, adjusted, strict=True):
            r["p_holm"] = p
        rows += block
    return pd.DataFrame(rows, columns=cols)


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


_SENSITIVITY_COLUMNS = [
    "measure",
    "parameter",
    "method",
    "S1",
    "S1_low",
    "S1_high",
    "ST",
    "ST_low",
    "ST_high",
    "mu_star",
    "mu_star_low",
    "mu_star_high",
    "mu",
    "sigma",
    "warning",
]


def sensitivity(design, outputs: dict, level: float = 0.95, seed: int = SEED, notes=None):
    """Sensitivity indices of a Sobol or Morris design, as SALib estimates them.

    Estimates and intervals (``estimate -+ half-width``) are SALib's, nothing clipped; the
    ``warning`` column names what cannot be right (:func:`sobol_warnings`) and a design of
    fewer than :data:`MIN_SOBOL_SAMPLES` base samples (:data:`MIN_MORRIS_TRAJECTORIES`
    trajectories).

    Args:
        design: The :class:`~culture_sim.scenario.design.Design` (its points in order).
        outputs: measure -> one value per design point, in design order.
        level: Confidence level of the intervals.
        seed: Seed of SALib's bootstrap.
        notes: measure -> a warning for each of its rows (e.g. censored values).

    Returns:
        A DataFrame with the columns of ``sensitivity.csv`` (one row per measure x parameter);
        a measure with a missing value, or the same value everywhere, gets no rows.
    """
    import pandas as pd

    rows = []
    problem = design.problem()
    few = _too_few(design)
    for m, y in outputs.items():
        y = np.asarray(y, dtype=float)
        if y.size != len(design.points) or np.isnan(y).any() or np.ptp(y) == 0:
            continue  # a missing value, or a constant measure (no variance to share out)
        extra = [w for w in (few, (notes or {}).get(m)) if w]
        with warnings.catch_warnings(), np.errstate(all="ignore"):
            warnings.simplefilter("ignore")  # zero variance: the indices are NaN
            rng = np.random.default_rng(seed)  # SALib seeds only a true seed: 0 is unseeded
            if design.kind == "sobol":
                rows += _sobol_rows(problem, m, y, level, rng, extra)
            elif design.kind == "morris":
                rows += _morris_rows(design, problem, m, y, level, rng, extra)
    return pd.DataFrame(rows, columns=_SENSITIVITY_COLUMNS)


def _too_few(design) -> str | None:
    least = MIN_SOBOL_SAMPLES if design.kind == "sobol" else MIN_MORRIS_TRAJECTORIES
    if design.samples < least:
        return f"too few samples ({design.samples} < {least})"
    return None


def _sobol_rows(problem, m, y, level, rng, extra) -> list[dict]:
    from ..scenario.design import salib

    sobol = salib("SALib.analyze.sobol", "sobol")
    res = sobol.analyze(
        problem, y, calc_second_order=False, num_resamples=1000, conf_level=level, seed=rng
    )
    rows = []
    for k, name in enumerate(problem["names"]):
        s1, s1c = float(res["S1"][k]), float(res["S1_conf"][k])
        st, stc = float(res["ST"][k]), float(res["ST_conf"][k])
        found = sobol_warnings(s1, s1 - s1c, s1 + s1c, st, st - stc, st + stc)
        rows.append(
            {
                "measure": m,
                "parameter": name,
                "method": "sobol",
                "S1": s1,
                "S1_low": s1 - s1c,
                "S1_high": s1 + s1c,
                "ST": st,
                "ST_low": st - stc,
                "ST_high": st + stc,
                "warning": "; ".join(found + extra),
            }
        )
    return rows


def sobol_warnings(s1, s1_low, s1_high, st, st_low, st_high) -> list[str]:
    """What cannot be right in a parameter's Sobol estimates (empty: nothing).

    An index outside ``[0, 1]`` beyond its interval (the whole interval outside), ``S1 > ST``
    beyond their intervals (``S1_low > ST_high``: the first-order share exceeds the total),
    an interval wider than 1 (it says nothing about an index in ``[0, 1]``).

    Examples:
        >>> sobol_warnings(1.17, -0.13, 2.47, 0.5, 0.4, 0.6)
        ['S1 interval wider than 1']
        >>> sobol_warnings(0.3, 0.25, 0.35, 0.2, 0.15, 0.22)
        ['S1 > ST beyond their intervals']
    """
    found = []
    for name, low, high in (("S1", s1_low, s1_high), ("ST", st_low, st_high)):
        if high < 0 or low > 1:
            found.append(f"{name} outside [0, 1] beyond its interval")
    if s1_low > st_high:
        found.append("S1 > ST beyond their intervals")
    for name, low, high in (("S1", s1_low, s1_high), ("ST", st_low, st_high)):
        if high - low > 1:
            found.append(f"{name} interval wider than 1")
    return found


def _morris_rows(design, problem, m, y, level, rng, extra) -> list[dict]:
    from ..scenario.design import salib

    morris = salib("SALib.analyze.morris", "morris")
    res = morris.analyze(
        problem,
        design.unit,
        y,
        num_resamples=1000,
        conf_level=level,
        num_levels=design.levels,
        seed=rng,
    )
    rows = []
    for k, name in enumerate(problem["names"]):
        ms, msc = float(res["mu_star"][k]), float(res["mu_star_conf"][k])
        rows.append(
            {
                "measure": m,
                "parameter": name,
                "method": "morris",
                "mu_star": ms,
                "mu_star_low": ms - msc,
                "mu_star_high": ms + msc,
                "mu": float(res["mu"][k]),
                "sigma": float(res["sigma"][k]),
                "warning": "; ".join(extra),
            }
        )
    return rows


def design_of_folder(folder: Folder):
    """The folder's design, redrawn from the manifest's scenario (``None`` without one)."""
    c = folder.content
    if not c or not c.get("design"):
        return None
    from ..scenario.design import design_of
    from ..scenario.schema import Scenario

    return design_of(Scenario.model_validate(c))


def run_length(folder: Folder):
    """Each run's number of learning exposures (``None`` where the folder does not say)."""
    if "exposures" in folder.points:
        by_point = dict(zip(folder.points["point_id"], folder.points["exposures"], strict=True))
        return folder.runs["point_id"].map(by_point).to_numpy(float)
    e = _learning_exposures(folder.content)
    return None if e is None else np.full(len(folder.runs), float(e))


def missing_values(folder: Folder, measures: Sequence[str]) -> list[tuple[str, int, int]]:
    """``(measure, runs without a value, runs)`` of each measure empty in some runs."""
    out = []
    for m in measures:
        k = int(folder.runs[m].isna().sum())
        if 0 < k:
            out.append((m, k, len(folder.runs)))
    return out


def _censored(folder: Folder, measures: Sequence[str]):
    """The runs' values with :data:`CENSORED_AT_RUN_LENGTH` times filled, and the notes."""
    values = folder.runs[list(measures)].copy()
    length = run_length(folder)
    notes = {}
    for m, k, n in missing_values(folder, measures):
        if m in CENSORED_AT_RUN_LENGTH and length is not None:
            empty = values[m].isna().to_numpy()
            values.loc[empty, m] = length[empty]
            notes[m] = f"censored: {k} of {n} runs without a value counted at the run length"
        else:
            notes[m] = f"{k} of {n} runs without a value left out of their point's mean"
    return values, notes


def sensitivity_table(folder: Folder, design, measures: Sequence[str], seed: int = SEED):
    """``sensitivity.csv`` of a Sobol or Morris folder, per grid point of a crossed sweep."""
    import pandas as pd

    values, notes = _censored(folder, measures)
    per_point = values.groupby(folder.runs["point_id"]).mean()
    n = len(design.points)
    n_grid = max(1, len(folder.points) // n)
    tables = []
    for g in range(n_grid):
        ids = np.arange(g * n, (g + 1) * n)
        y = per_point.reindex(ids)
        table = sensitivity(design, {m: y[m].to_numpy() for m in measures}, seed=seed, notes=notes)
        if n_grid > 1:
            grid = folder.points[folder.points["point_id"] == g * n]
            fixed = [c for c in folder.parameters if c not in {p.name for p in design.parameters}]
            text = " ".join(f"{c}={grid[c].iloc[0]}" for c in fixed)
            table.insert(0, "grid", text)
        tables.append(table)
    return pd.concat(tables, ignore_index=True)


def at_bounds(folder: Folder, measures: Sequence[str]) -> list[tuple[str, str, int, int]]:
    """Measures at one of their bounds in most runs: ``(measure, bound, runs at it, runs)``.

    Bounds are the measure's (:data:`MEASURES`) and, with ``n_agents`` in ``runs.csv``, those
    of a population of that size: ``consensus`` at least ``1 / n_agents``,
    ``diversity_simpson`` at most ``1 - 1 / n_agents``, ``diversity_shannon`` at most
    ``log n_agents`` (every agent in a class of its own).
    """
    agents = folder.agents
    per_run = {
        "consensus": ("1 / n_agents", lambda n: 1.0 / n),
        "diversity_simpson": ("1 - 1 / n_agents", lambda n: 1.0 - 1.0 / n),
        "diversity_shannon": ("log n_agents", np.log),
    }
    out = []
    for m in measures:
        x = folder.runs[m].to_numpy(float)
        ok = ~np.isnan(x)
        if ok.sum() < 2:
            continue
        lo, hi = measure_of(m).bounds
        sides = [(f"{lo:g}", np.full(x.shape, lo)), (f"{hi:g}", np.full(x.shape, hi))]
        if m in per_run and agents is not None:
            text, bound = per_run[m]
            sides.append((text, bound(np.maximum(agents, 1.0))))
        for text, b in sides:
            at = ok & np.isfinite(b) & (np.abs(x - b) <= 1e-9 * np.maximum(1.0, np.abs(b)))
            if at.sum() > SATURATED_SHARE * ok.sum():
                out.append((m, text, int(at.sum()), int(ok.sum())))
                break
    return out


# --- the command ----------------------------------------------------------------------------
