"""``sensitivity.csv``: the sensitivity indices of a Sobol or Morris design (SALib).

Sobol designs: first-order and total indices ``S1, ST`` with their 95 % intervals; Morris
designs: ``mu_star`` (with its interval), ``mu`` and ``sigma`` of the elementary effects, per
parameter and measure, as estimated (nothing clipped), with a ``warning`` naming what cannot be
right (:func:`sobol_warnings`). Run results are averaged over replicates per point; times that
never happened count as the run's length
(:data:`~culture_sim.analysis.folder.CENSORED_AT_RUN_LENGTH`).
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence

import numpy as np
import pandas as pd

from ..scenario.design import design_of, salib
from ..scenario.schema import Scenario
from .folder import CENSORED_AT_RUN_LENGTH, Folder, missing_values, run_length
from .intervals import SEED

__all__ = [
    "sensitivity",
    "sensitivity_table",
    "sobol_warnings",
    "design_of_folder",
    "SENSITIVITY_COLUMNS",
    "MIN_SOBOL_SAMPLES",
    "MIN_MORRIS_TRAJECTORIES",
]

#: Base samples below which a Sobol design's indices are flagged: SALib's 95 % intervals of
#: the Ishigami function's S1 cover 87-89 % below 64 samples, 95 % or more from 64 on
#: (docs/designs.md).
MIN_SOBOL_SAMPLES = 64
#: Trajectories below which a Morris design's effects are flagged.
MIN_MORRIS_TRAJECTORIES = 10

#: The columns of ``sensitivity.csv``.
SENSITIVITY_COLUMNS = [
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
    return pd.DataFrame(rows, columns=SENSITIVITY_COLUMNS)


def _too_few(design) -> str | None:
    least = MIN_SOBOL_SAMPLES if design.kind == "sobol" else MIN_MORRIS_TRAJECTORIES
    if design.samples < least:
        return f"too few samples ({design.samples} < {least})"
    return None


def _sobol_rows(problem, m, y, level, rng, extra) -> list[dict]:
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
    return design_of(Scenario.model_validate(c))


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
