"""Acquisitions: when each imitator first acquired, from whom, along which path; phase identity.

Pure functions of per agent x exposure arrays, called by the model at the end of a run
(and, for :func:`phase_identity`, as windows are written). Definitions are in
``docs/measures.md`` ("Diffusion"):

- :func:`first_sources`: the first exposure in which each imitator ``acquired`` (performs a
  seeded tradition) and the model it attended in that exposure (its *source*).
- :func:`valid_links` and :func:`path_lengths`: the number of links from a demonstrator to
  each imitator following the sources back (a demonstrator has 0). A link counts when the
  source performed the tradition the imitator acquired in the exposure it was watched: a
  demonstrator of that tradition, or an imitator that performed it then (``acquired``).
  Anything else (a source that did not perform it, a cycle of sources) leaves the length
  empty. On a path graph the length is the distance.
- :func:`t50_acquired`: the first exposure by which at least half of the reachable
  imitators have acquired at least once (cumulative), beside ``t50``, the first exposure
  at which at least half *perform* it.
- :func:`tradition_rows`: per tradition label, whether it was seeded, the first exposure an
  imitator performed it, and its peak and final shares of the imitators.
- :func:`phase_identity`: the share of ticks equal to the origin's at the best cyclic
  shift of the exposure (the identity ``acquired`` uses), where ``action_identity`` compares
  tick by tick and so reads a behaviour performed one tick late as unrelated.
"""

from __future__ import annotations

from collections.abc import Sequence

import numba
import numpy as np

from .diffusion import acquisition_exposure

__all__ = [
    "ACQUISITION_COLUMNS",
    "TRADITION_COLUMNS",
    "first_sources",
    "valid_links",
    "path_lengths",
    "t50_acquired",
    "tradition_rows",
    "phase_identity",
]

#: ``acquisitions.csv`` columns after the run columns (one row per imitator).
ACQUISITION_COLUMNS = (
    "agent",
    "first_exposure",
    "source",
    "source_distance",
    "path_length",
    "distance",
    "tradition",
)
#: ``traditions.csv`` columns after the run columns (one row per tradition label).
TRADITION_COLUMNS = ("tradition", "seeded", "first_exposure", "peak_share", "final_share")


def first_sources(acquired: np.ndarray, attended: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """First acquisition exposure of each row and the model attended in it.

    Args:
        acquired: ``(m, X)`` whether each imitator performs a seeded tradition per exposure.
        attended: ``(m, X)`` the index of the model it attended per exposure (-1: none).

    Returns:
        ``first`` ``(m,)`` (``nan``: never acquired) and ``source`` ``(m,)`` (-1: never
        acquired, or no model in that exposure).

    Examples:
        >>> a = np.array([[0, 1, 1], [0, 0, 0]], bool)
        >>> first, source = first_sources(a, np.array([[4, 5, 6], [7, 8, 9]]))
        >>> first.tolist(), source.tolist()
        ([1.0, nan], [5, -1])
    """
    first = acquisition_exposure(acquired)
    attended = np.asarray(attended)
    got = ~np.isnan(first)
    source = np.full(len(first), -1, dtype=np.int64)
    rows = np.flatnonzero(got)
    source[rows] = attended[rows, first[rows].astype(np.int64)]
    return first, source


def valid_links(
    source: np.ndarray,
    watched: np.ndarray,
    tradition: np.ndarray,
    codes: np.ndarray,
    acquired: np.ndarray,
    seed_code: np.ndarray,
) -> np.ndarray:
    """Whether each agent's source performed the tradition it acquired, when it watched it.

    All arrays are over the agents of a run (demonstrators included).

    Args:
        source: ``(n,)`` the source's index (-1: none).
        watched: ``(n,)`` the source's exposure the agent watched when it acquired (its own
            exposure when all learn at once; the demonstration in generations).
        tradition: ``(n,)`` the code of the tradition acquired (-1: none).
        codes: ``(n, X)`` every agent's tradition code per exposure.
        acquired: ``(n, X)`` whether it performed a seeded tradition.
        seed_code: ``(n,)`` the tradition code a demonstrator performs (-1: an imitator).

    Returns:
        ``(n,)``: the source is a demonstrator of that tradition, or an imitator that
        performed it (acquired) in the watched exposure.

    Examples:
        >>> valid_links(np.array([-1, 0, 1]), np.array([0, 0, 0]), np.array([-1, 0, 0]),
        ...             np.array([[0], [0], [2]]), np.array([[0], [1], [0]], bool),
        ...             np.array([0, -1, -1])).tolist()
        [False, True, True]
    """
    source = np.asarray(source, dtype=np.int64)
    tradition = np.asarray(tradition, dtype=np.int64)
    seed_code = np.asarray(seed_code, dtype=np.int64)
    src, at = np.maximum(source, 0), np.asarray(watched, dtype=np.int64)
    by_seed = seed_code[src] == tradition
    performed = np.asarray(acquired, dtype=bool)[src, at]
    performed &= np.asarray(codes)[src, at] == tradition
    by_imitator = (seed_code[src] < 0) & performed
    return (source >= 0) & (tradition >= 0) & (by_seed | by_imitator)


def path_lengths(source: np.ndarray, valid: np.ndarray, seed: np.ndarray) -> np.ndarray:
    """Links back to a seed following the sources (``nan`` where the chain breaks or loops).

    Pointer doubling: ``O(n log n)`` array operations, no Python loop per agent.

    Args:
        source: ``(n,)`` each agent's source (read only where ``valid``).
        valid: ``(n,)`` whether the link to the source counts (:func:`valid_links`).
        seed: ``(n,)`` the demonstrators (length 0).

    Examples:
        >>> path_lengths(np.array([-1, 0, 1, 3]), np.array([0, 1, 1, 1], bool),
        ...              np.array([1, 0, 0, 0], bool)).tolist()
        [0.0, 1.0, 2.0, nan]
    """
    valid = np.asarray(valid, dtype=bool)
    n = len(valid)
    parent = np.where(valid, np.asarray(source, dtype=np.int64), np.arange(n))
    depth = valid.astype(np.int64)
    for _ in range(max(1, int(n).bit_length() + 1)):
        depth = depth + depth[parent]  # (a root's depth is 0: adding it changes nothing)
        parent = parent[parent]
    ends = parent[parent] == parent  # a chain that reached its root (not a cycle)
    return np.where(ends & np.asarray(seed, dtype=bool)[parent], depth, np.nan).astype(float)


def t50_acquired(acquired: np.ndarray, reachable: np.ndarray, last: int | None = None):
    """First exposure by which at least half of the reachable imitators have ever acquired.

    Args:
        acquired: ``(m, X)`` whether each imitator performs a seeded tradition per exposure.
        reachable: ``(m,)`` whether some demonstrator reaches it.
        last: The final exposure (default ``X - 1``).

    Returns:
        The exposure, or ``None`` (no reachable imitator, or fewer than half ever acquire).

    Examples:
        >>> t50_acquired(np.array([[1, 0, 0], [0, 0, 1]], bool), np.ones(2, bool))
        0
    """
    a = np.asarray(acquired, dtype=bool)
    reachable = np.asarray(reachable, dtype=bool)
    n = int(reachable.sum())
    if n == 0 or a.shape[1] == 0:
        return None
    last = a.shape[1] - 1 if last is None else int(last)
    ever = np.logical_or.accumulate(a[reachable, : last + 1], axis=1)
    half = np.flatnonzero(ever.sum(axis=0) / n >= 0.5)
    return int(half[0]) if half.size else None


def tradition_rows(codes: np.ndarray, names: Sequence[str], n_seeded: int) -> dict[str, list]:
    """``traditions.csv``'s columns: every seeded label, and every other label imitators held.

    Args:
        codes: ``(m, X)`` the imitators' tradition codes per exposure (-1: no window).
        names: The label of each code (the seeded traditions first).
        n_seeded: How many codes are seeded traditions.

    Returns:
        :data:`TRADITION_COLUMNS`, one entry per label in code order: ``tradition, seeded,
        first_exposure`` (the first exposure an imitator performed it; ``None``: never),
        ``peak_share`` and ``final_share`` (of the ``m`` imitators; the final exposure is
        the last of ``codes``). Counted over the labels held, not over every label.

    Examples:
        >>> tradition_rows(np.array([[1, 0], [1, 1]]), ["a", "e1"], 1)["final_share"]
        [0.5, 0.5]
    """
    codes = np.asarray(codes, dtype=np.int64)
    m, X = codes.shape
    held = codes >= 0
    exposure = np.broadcast_to(np.arange(X, dtype=np.int64), codes.shape)[held]
    key, count = np.unique(codes[held] * max(X, 1) + exposure, return_counts=True)
    code, e = key // max(X, 1), key % max(X, 1)
    labels, start = np.unique(code, return_index=True)  # keys sorted: first e per code first
    rows = np.union1d(labels, np.arange(n_seeded)).astype(np.int64)
    at = np.searchsorted(labels, rows)
    found = at < len(labels)
    found[found] = labels[at[found]] == rows[found]
    first = np.full(len(rows), -1, dtype=np.int64)
    peak = np.zeros(len(rows), dtype=np.int64)
    final = np.zeros(len(rows), dtype=np.int64)
    if len(labels):
        first[found] = e[start][at[found]]
        peak[found] = np.maximum.reduceat(count, start)[at[found]]
        last = e == X - 1
        final[np.searchsorted(rows, code[last])] = count[last]
    n = max(m, 1)
    return {
        "tradition": [names[k] for k in rows.tolist()],
        "seeded": (rows < n_seeded).tolist(),
        "first_exposure": [None if f < 0 else f for f in first.tolist()],
        "peak_share": (peak / n).tolist(),
        "final_share": (final / n).tolist(),
    }


@numba.njit(cache=True)
def _phase_nb(codes, which, doubled, out):  # pragma: no cover - compiled
    # row a against reference r = which[a] (doubled[r]: its T tick codes twice, so that
    # doubled[r, t + s] is its tick (t + s) mod T): the most equal ticks over the shifts,
    # up to a shift at which every tick is equal
    A, T = codes.shape
    for a in range(A):
        r = which[a]
        if r < 0 or T == 0:
            continue
        best = 0
        for s in range(T):
            same = 0
            for t in range(T):  # no branch: the compiler compares many ticks at once
                same += codes[a, t] == doubled[r, t + s]
            best = max(best, same)
            if best == T:
                break
        out[a] = best / T


def phase_identity(codes: np.ndarray, refs: Sequence[np.ndarray], which: np.ndarray) -> np.ndarray:
    """Share of ticks equal to the reference's at the best cyclic shift, per row.

    The share ``max_s (1/T) #{t : c(t) = r((t + s) mod T)}`` over the shifts ``s``: 1 for
    a faithful copy performed at another phase of the window.

    Args:
        codes: ``(A, T)`` one code per tick of each row (equal iff the actions are equal,
            e.g. :func:`culture_sim.measures.action_codes` over the row's own joints).
        refs: The references' tick codes (each ``(T,)``; another length does not apply).
        which: ``(A,)`` each row's reference in ``refs`` (-1: none).

    Returns:
        ``(A,)`` shares in ``[0, 1]``; ``nan`` where there is no reference, or one of
        another length.

    Examples:
        >>> phase_identity(np.array([[2, 3, 4, 1], [1, 1, 1, 1]]), [np.array([1, 2, 3, 4])],
        ...                np.array([0, -1])).tolist()
        [1.0, nan]
    """
    codes = np.ascontiguousarray(codes, dtype=np.int64)
    which = np.ascontiguousarray(which, dtype=np.int64)
    out = np.full(len(codes), np.nan)
    if not len(refs) or not len(codes):
        return out
    T = codes.shape[1]
    own = np.array([len(r) == T for r in refs])  # another length does not apply
    which = np.where((which >= 0) & own[np.maximum(which, 0)], which, -1)
    doubled = np.zeros((len(refs), 2 * T), dtype=np.int64)
    for r, ref in enumerate(refs):
        if own[r]:
            doubled[r] = np.concatenate([ref, ref])
    _phase_nb(codes, which, doubled, out)
    return out
