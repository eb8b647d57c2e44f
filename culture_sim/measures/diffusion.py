"""Diffusion over a network: who acquired a tradition, when, how far, and agreement.

Pure functions of per agent x exposure arrays (the model calls them once at the end of a
run; they hold no Python loop per agent). Definitions are in ``docs/measures.md``
("Diffusion"):

- :func:`acquisition_exposure`: the first exposure at which an imitator performs a seeded
  tradition (``acquired``); ``nan`` for those that never do.
- :func:`diffusion_curves`: per seeded tradition and exposure, the imitators performing it
  (*adopters*) and their share of the imitators the tradition can reach (those with a path
  from one of its demonstrators along observation edges).
- :func:`spread`: ``spread_share`` (final share of reachable imitators performing a seeded
  tradition), ``t50`` (first exposure at which that share reaches one half),
  ``spread_radius`` (largest distance of an imitator that acquired) and
  ``acquisition_distance_rho`` (Spearman's rho between acquisition exposure and distance).
- :func:`consensus_exposure`: the first exposure from which one tradition label holds every
  imitator of each connected component, for ``stable_for`` exposures in a row.
- :func:`fidelity_by_distance`: the fidelity to the origin at the final exposure, averaged
  per distance.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "DIFFUSION_SUMMARY",
    "DIFFUSION_COLUMNS",
    "FIDELITY_BY_DISTANCE_COLUMNS",
    "FIDELITY_MEANS",
    "TRANSMISSION_COLUMNS",
    "acquisition_exposure",
    "diffusion_curves",
    "spread",
    "spearman_rho",
    "consensus_exposure",
    "fidelity_by_distance",
]

#: ``runs.csv`` columns of the diffusion measures (besides ``stable_tick``, ``consensus_tick``).
DIFFUSION_SUMMARY = ("spread_share", "t50", "spread_radius", "acquisition_distance_rho")
#: ``diffusion.csv`` columns after the run columns.
DIFFUSION_COLUMNS = ("exposure", "tradition", "adopters", "reachable", "share")
#: The exposures columns averaged per distance in ``fidelity_by_distance.csv``.
FIDELITY_MEANS = (
    "action_identity_to_origin",
    "shape_disparity_to_origin",
    "action_edit_distance_to_origin",
    "phase_identity_to_origin",
)
#: ``fidelity_by_distance.csv`` columns after the run columns.
FIDELITY_BY_DISTANCE_COLUMNS = ("distance", "group", "count", *FIDELITY_MEANS, "acquired_share")
#: ``transmission.csv`` columns after the run columns.
TRANSMISSION_COLUMNS = ("agent", "exposure", "model", "tradition", "model_tradition", "same_class")


def acquisition_exposure(acquired: np.ndarray) -> np.ndarray:
    """First exposure at which each row is ``True``; ``nan`` where it never is.

    Examples:
        >>> acquisition_exposure(np.array([[0, 1, 1], [0, 0, 0], [1, 0, 1]], bool)).tolist()
        [1.0, nan, 0.0]
    """
    a = np.asarray(acquired, dtype=bool)
    first = np.argmax(a, axis=1).astype(float) if a.shape[1] else np.zeros(len(a))
    first[~a.any(axis=1)] = np.nan
    return first


def diffusion_curves(
    codes: np.ndarray, acquired: np.ndarray, seeded: list[int], reach: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Adopters of each seeded tradition per exposure, and the imitators it can reach.

    Args:
        codes: ``(m, X)`` tradition codes of the imitators per exposure.
        acquired: ``(m, X)`` whether each performs a seeded tradition.
        seeded: The codes of the seeded traditions (one per tradition).
        reach: ``(K, m)`` whether tradition ``k`` can reach each imitator.

    Returns:
        ``adopters`` ``(K, X)`` and ``reachable`` ``(K,)``. Only reachable adopters count.

    Examples:
        >>> c = np.array([[0, 0], [1, 0]]); a = np.ones((2, 2), bool)
        >>> ad, r = diffusion_curves(c, a, [0, 1], np.ones((2, 2), bool))
        >>> ad.tolist(), r.tolist()
        ([[1, 2], [1, 0]], [2, 2])
    """
    codes = np.asarray(codes)
    acquired = np.asarray(acquired, dtype=bool)
    reach = np.asarray(reach, dtype=bool).reshape(len(seeded), codes.shape[0])
    adopters = np.zeros((len(seeded), codes.shape[1]), dtype=np.int64)
    for k, code in enumerate(seeded):
        adopters[k] = ((codes == code) & acquired & reach[k][:, None]).sum(axis=0)
    return adopters, reach.sum(axis=1)


def _ranks(x: np.ndarray) -> np.ndarray:
    """Ranks 1..n, ties given their average rank (``scipy.stats.rankdata``'s default)."""
    _, inv, counts = np.unique(x, return_inverse=True, return_counts=True)
    upper = np.cumsum(counts)
    return ((upper - (counts - 1) / 2.0)[inv.ravel()]).astype(float)


def spearman_rho(x: np.ndarray, y: np.ndarray) -> float | None:
    """Spearman's rank correlation (average ranks for ties); ``None`` if undefined.

    Examples:
        >>> spearman_rho(np.array([1, 2, 3, 4]), np.array([0, 0, 1, 5]))
        0.9486832980505138
        >>> spearman_rho(np.array([1, 1]), np.array([2, 3])) is None
        True
    """
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    if len(x) < 2:
        return None
    rx, ry = _ranks(x) - (len(x) + 1) / 2, _ranks(y) - (len(y) + 1) / 2
    den = np.sqrt((rx * rx).sum() * (ry * ry).sum())
    if den == 0:
        return None
    return float((rx * ry).sum() / den)


def spread(
    acquired: np.ndarray, reachable: np.ndarray, distance: np.ndarray, last: int | None = None
) -> dict:
    """``spread_share``, ``t50``, ``spread_radius``, ``acquisition_distance_rho`` of a run.

    Args:
        acquired: ``(m, X)`` whether each imitator performs a seeded tradition per exposure.
        reachable: ``(m,)`` whether some demonstrator reaches it.
        distance: ``(m,)`` its distance from the nearest demonstrator (``nan``: none).
        last: The final exposure (default ``X - 1``).

    Returns:
        The four values; ``None`` where they do not apply (no reachable imitator, nobody
        acquired, or the share never reaches one half for ``t50``).

    Examples:
        >>> acq = np.array([[0, 1, 1], [0, 0, 1], [0, 0, 0]], bool)
        >>> spread(acq, np.ones(3, bool), np.array([1.0, 2.0, 3.0]))["t50"]
        2
    """
    acquired = np.asarray(acquired, dtype=bool)
    reachable = np.asarray(reachable, dtype=bool)
    out = dict.fromkeys(DIFFUSION_SUMMARY)
    n = int(reachable.sum())
    if n == 0 or acquired.shape[1] == 0:
        return out
    last = acquired.shape[1] - 1 if last is None else int(last)
    share = (acquired & reachable[:, None]).sum(axis=0) / n
    out["spread_share"] = float(share[last])
    half = np.nonzero(share[: last + 1] >= 0.5)[0]
    out["t50"] = int(half[0]) if half.size else None
    first = acquisition_exposure(acquired[:, : last + 1])
    got = ~np.isnan(first) & reachable
    if got.any():
        out["spread_radius"] = int(np.nanmax(np.asarray(distance, dtype=float)[got]))
        out["acquisition_distance_rho"] = spearman_rho(first[got], np.asarray(distance)[got])
    return out


def consensus_exposure(codes: np.ndarray, component: np.ndarray, stable_for: int) -> int | None:
    """First exposure from which each component's imitators share one label for a while.

    Args:
        codes: ``(m, X)`` tradition codes of the imitators per exposure (``-1``: no window).
        component: ``(m,)`` the connected component of each imitator.
        stable_for: Exposures the agreement (on the same label) must last.

    Returns:
        The exposure, or ``None`` when no such stretch of ``stable_for`` exposures exists.

    Examples:
        >>> c = np.array([[0, 1, 1, 1], [2, 1, 1, 1], [5, 5, 7, 7]])
        >>> consensus_exposure(c, np.array([0, 0, 1]), 2), consensus_exposure(c, np.zeros(3), 2)
        (2, None)
    """
    codes = np.asarray(codes)
    m, X = codes.shape
    s = int(stable_for)
    if m == 0 or X < s:
        return None
    order = np.argsort(np.asarray(component), kind="stable")
    comp = np.asarray(component)[order]
    starts = np.concatenate([[0], np.nonzero(comp[1:] != comp[:-1])[0] + 1])
    c = codes[order]
    lo, hi = np.minimum.reduceat(c, starts, axis=0), np.maximum.reduceat(c, starts, axis=0)
    agree = ((lo == hi) & (lo >= 0)).all(axis=0)  # (X,)
    same = np.ones(X, dtype=bool)
    same[1:] = (lo[:, 1:] == lo[:, :-1]).all(axis=0)  # same label as the exposure before
    for e in range(X - s + 1):
        if agree[e : e + s].all() and same[e + 1 : e + s].all():
            return e
    return None


def fidelity_by_distance(
    distance: np.ndarray, values: dict[str, np.ndarray], acquired: np.ndarray | None = None
) -> list[dict]:
    """Rows of ``fidelity_by_distance.csv``: per distance, count and mean of each measure.

    Args:
        distance: ``(m,)`` distances of the final-exposure rows (``nan``: unreached, left out).
        values: ``{column: (m,)}`` the fidelity columns (``nan``: does not apply, left out of
            that mean).
        acquired: ``(m,)`` whether each row acquired; given, the rows of every distance
            (``group`` ``all``) are followed by the same measures over the acquirers alone
            (``group`` ``acquired``: count 0 and no means at a distance where none did),
            and both rows of a distance say which share of its rows acquired
            (``acquired_share``).

    Examples:
        >>> fidelity_by_distance(np.array([1.0, 1.0, 2.0]),
        ...                      {"action_identity_to_origin": np.array([1.0, 0.5, np.nan])})
        [{'distance': 1, 'count': 2, 'action_identity_to_origin': 0.75}, {'distance': 2, 'count': 1, 'action_identity_to_origin': None}]
    """  # noqa: E501
    d = np.asarray(distance, dtype=float)
    ok = ~np.isnan(d)
    if not ok.any():
        return []
    levels, inv = np.unique(d[ok], return_inverse=True)
    if acquired is None:
        return _distance_means(levels, inv, {c: np.asarray(v)[ok] for c, v in values.items()})
    got = np.asarray(acquired, dtype=bool)[ok]
    share = np.bincount(inv[got], minlength=len(levels)) / np.bincount(inv, minlength=len(levels))
    rows = []
    for group, keep in (("all", np.ones(len(inv), dtype=bool)), ("acquired", got)):
        means = _distance_means(
            levels, inv[keep], {c: np.asarray(v)[ok][keep] for c, v in values.items()}
        )
        for k, row in enumerate(means):
            row = {"distance": row.pop("distance"), "group": group, **row}
            row["acquired_share"] = float(share[k])
            rows.append(row)
    return rows


def _distance_means(levels: np.ndarray, inv: np.ndarray, values: dict) -> list[dict]:
    """Per level, the rows' count and each column's mean over its values (nan: left out)."""
    counts = np.bincount(inv, minlength=len(levels))
    means = {}
    for col, v in values.items():
        v = np.asarray(v, dtype=float)
        has = ~np.isnan(v)
        num = np.bincount(inv[has], weights=v[has], minlength=len(levels))
        den = np.bincount(inv[has], minlength=len(levels))
        means[col] = np.where(den > 0, num / np.maximum(den, 1), np.nan)
    rows = []
    for k, level in enumerate(levels.tolist()):
        row = {"distance": int(level), "count": int(counts[k])}
        for col in values:
            x = float(means[col][k])
            row[col] = None if np.isnan(x) else x
        rows.append(row)
    return rows
