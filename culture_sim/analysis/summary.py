"""Statistics of a results folder: ``culture-sim analyse RESULTS [--measure M ...]``.

From the folder alone (its tables and ``manifest.json``) :func:`~culture_sim.analysis.analyse`
writes:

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

This module makes ``summary.csv`` and names the measures at a bound. The rest lives beside it
(and its public names can be imported from here as well): :mod:`~culture_sim.analysis.folder`
(the runs and their measures), :mod:`~culture_sim.analysis.intervals` (a mean's interval),
:mod:`~culture_sim.analysis.comparisons` (``comparisons.csv``) and
:mod:`~culture_sim.analysis.sensitivity` (``sensitivity.csv``).

Every resampling is seeded (:data:`SEED`, or ``--seed``): the same folder gives the same bytes.

Examples:
    >>> est = mean_interval([0.9, 1.0, 1.0, 1.0], bounds=(0.0, 1.0))
    >>> est.n, est.mean, est.high <= 1.0
    (4, 0.975, True)
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pandas as pd

from .comparisons import (
    MAX_ALL_PAIRS,
    Comparison,
    compare,
    comparisons_table,
    holm,
    seed_pairs,
    welch_interval,
)
from .folder import (
    CENSORED_AT_RUN_LENGTH,
    MEASURES,
    WHY_MISSING,
    AnalysisError,
    Folder,
    Measure,
    available_measures,
    measure_of,
    missing_values,
    run_length,
    run_measures,
)
from .intervals import (
    MIN_BOOTSTRAP_RUNS,
    N_RESAMPLES,
    SEED,
    Estimate,
    mean_interval,
    mean_intervals,
)
from .sensitivity import (
    MIN_MORRIS_TRAJECTORIES,
    MIN_SOBOL_SAMPLES,
    design_of_folder,
    sensitivity,
    sensitivity_table,
    sobol_warnings,
)

__all__ = [
    "Measure",
    "MEASURES",
    "WHY_MISSING",
    "CENSORED_AT_RUN_LENGTH",
    "Estimate",
    "Comparison",
    "AnalysisError",
    "Folder",
    "mean_interval",
    "mean_intervals",
    "compare",
    "comparisons_table",
    "seed_pairs",
    "welch_interval",
    "holm",
    "run_measures",
    "available_measures",
    "measure_of",
    "missing_values",
    "run_length",
    "summary_table",
    "at_bounds",
    "sensitivity",
    "sensitivity_table",
    "sobol_warnings",
    "design_of_folder",
    "MAX_ALL_PAIRS",
    "MAX_SHOWN",
    "MIN_BOOTSTRAP_RUNS",
    "MIN_SOBOL_SAMPLES",
    "MIN_MORRIS_TRAJECTORIES",
    "N_RESAMPLES",
    "SATURATED_SHARE",
    "SEED",
]

#: A measure at one of its bounds in more than this share of the runs is named in the report.
SATURATED_SHARE = 0.5
#: Points shown in the report's tables and the interval figures (the rest: summary.csv).
MAX_SHOWN = 30


def summary_table(folder: Folder, measures: Sequence[str], seed: int = SEED):
    """``summary.csv``: one row per point x measure."""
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
