"""Periods and cyclic keys of behaviours: what repeats, and equality up to a cyclic shift.

:func:`minimal_period` (and its compiled O(T) form :func:`period_linear`),
:func:`cyclic_key` (equal iff two behaviours agree up to a cyclic shift) and
:func:`cycle_key` (equal iff two behaviours repeat the same cycle, whatever the phase);
:func:`rotation_keys_nb` computes both keys for many behaviours at once, as the tradition
classes (:mod:`~culture_sim.measures.classes`) do.
"""

from __future__ import annotations

from collections.abc import Sequence

import numba
import numpy as np

from .metrics import action_codes

__all__ = [
    "minimal_period",
    "period_linear",
    "rotation_linear",
    "min_rotation",
    "cyclic_key",
    "cycle_key",
    "rotation_keys_nb",
]

#: Up to this length the vectorised T x T comparison is used (fast for short exposures);
#: beyond it the linear algorithms (a 10^5-tick exposure would need 80 GB as T x T int64).
_SQUARE_MAX = 256


def minimal_period(codes: Sequence[int]) -> int:
    """Smallest ``p >= 1`` with ``c[t] = c[t + p]`` for every ``t`` (``len(c)`` if none).

    Examples:
        >>> minimal_period([1, 2, 1, 2, 1]), minimal_period([3, 3, 3]), minimal_period([1, 2, 3])
        (2, 1, 3)
    """
    c = np.asarray(codes)
    T = len(c)
    if T <= 1:
        return max(T, 1)
    if T > _SQUARE_MAX:
        return int(period_linear(np.ascontiguousarray(c, dtype=np.int64)))
    idx = np.arange(T)
    rot = c[(idx[:, None] + idx[None, :]) % T]  # rot[p, t] = c[(t + p) % T]
    ok = ((rot == c[None, :]) | (idx[None, :] >= T - idx[:, None])).all(axis=1)
    ok[0] = False
    return int(np.argmax(ok)) if ok.any() else T


@numba.njit(cache=True)
def period_linear(c):  # pragma: no cover - compiled
    """:func:`minimal_period` of int64 codes in O(T): ``T`` minus the longest proper border.

    The border comes from the KMP prefix function; :mod:`culture_sim.measures.traditions` calls this
    from its own compiled class keys.
    """
    T = len(c)
    if T == 0:
        return 1
    border = np.zeros(T, dtype=np.int64)
    k = 0
    for i in range(1, T):
        while k and c[i] != c[k]:
            k = border[k - 1]
        if c[i] == c[k]:
            k += 1
        border[i] = k
    return T - border[T - 1]


def rotation_linear(c: list) -> int:
    """Start of the lexicographically smallest rotation of ``c``, in O(T) (Booth, 1980)."""
    n = len(c)
    f = [-1] * (2 * n)
    k = 0
    for j in range(1, 2 * n):
        cj = c[j % n]
        i = f[j - k - 1]
        while i != -1 and cj != c[(k + i + 1) % n]:
            if cj < c[(k + i + 1) % n]:
                k = j - i - 1
            i = f[i]
        if i == -1 and cj != c[(k + i + 1) % n]:
            if cj < c[(k + i + 1) % n]:
                k = j
            f[j - k] = -1
        else:
            f[j - k] = i + 1
    return k % n


def min_rotation(c: np.ndarray) -> np.ndarray:
    """The lexicographically smallest rotation of a non-negative integer sequence."""
    T = len(c)
    if T <= 1:
        return c
    if T > _SQUARE_MAX:
        return np.roll(c, -rotation_linear(np.asarray(c).tolist()))
    rot = c[(np.arange(T)[:, None] + np.arange(T)[None, :]) % T]
    raw = rot.astype(">u8").tobytes()  # big-endian: bytes order = numeric order
    w = 8 * T
    k = min(range(T), key=lambda i: raw[i * w : (i + 1) * w])
    return rot[k]


def cyclic_key(actions: np.ndarray, step: int = 10) -> tuple:
    """A key equal for two behaviours iff their actions agree up to a cyclic shift.

    The key is the joint count with the lexicographically smallest rotation of the action
    codes.

    Examples:
        >>> a = np.array([[10, 0], [0, 10], [0, 0]])
        >>> cyclic_key(a) == cyclic_key(np.roll(a, 2, axis=0)), cyclic_key(a) == cyclic_key(a[::-1])
        (True, False)
    """
    a = np.asarray(actions)
    c = action_codes(a, step) if a.size else np.zeros(0, dtype=np.int64)
    return (int(a.shape[1]) if a.ndim == 2 else 0, tuple(min_rotation(c).tolist()))


def cycle_key(actions: np.ndarray, step: int = 10) -> tuple | None:
    """The repeated block of a behaviour up to rotation, or ``None`` when nothing repeats.

    A behaviour whose minimal period ``p`` (:func:`minimal_period`) satisfies ``2 p <= T``
    shows a cycle at least twice; two windows cut at different phases of the same cycle have
    the same key even when ``p`` does not divide ``T`` (and so are no cyclic shift of each
    other).

    Examples:
        >>> cycle = np.array([[10, 0], [0, 10], [0, 0], [0, -10], [-10, 0]] * 20)
        >>> cyclic_key(cycle[:72]) == cyclic_key(cycle[3:75])   # 72 is no multiple of 5
        False
        >>> cycle_key(cycle[:72]) == cycle_key(cycle[3:75])
        True
    """
    a = np.asarray(actions)
    if not a.size:
        return None
    c = action_codes(a, step)
    p = minimal_period(c)
    if 2 * p > len(c):
        return None
    return (int(a.shape[1]), tuple(min_rotation(c[:p]).tolist()))


@numba.njit(cache=True)
def _least_rotation_nb(c, n):  # pragma: no cover - compiled
    # start of the lexicographically smallest rotation of c[:n] (two-pointer minimum
    # expression, O(n)): the rotation min_rotation returns
    i, j, k = 0, 1, 0
    while i < n and j < n and k < n:
        a, b = c[(i + k) % n], c[(j + k) % n]
        if a == b:
            k += 1
            continue
        if a > b:
            i += k + 1
        else:
            j += k + 1
        if i == j:
            j += 1
        k = 0
    return min(i, j)


@numba.njit(cache=True)
def rotation_keys_nb(codes):  # pragma: no cover - compiled
    """Both keys of each row of ``codes`` ``(R, T)``: ``(whole, period, cycle)``.

    ``whole[r]``: the smallest rotation of all ``T`` codes (what :func:`cyclic_key` holds);
    ``period[r]``: the minimal period ``p``; ``cycle[r, :p]``: the smallest rotation of the
    first ``p`` codes (what :func:`cycle_key` holds).
    """
    R, T = codes.shape
    whole = np.empty((R, T), dtype=np.int64)
    cycle = np.empty((R, T), dtype=np.int64)
    period = np.empty(R, dtype=np.int64)
    for r in range(R):
        c = codes[r]
        p = period_linear(c) if T else 0
        period[r] = p
        s = _least_rotation_nb(c, T)
        for t in range(T):
            whole[r, t] = c[(s + t) % T]
        s = _least_rotation_nb(c, p)
        for t in range(p):
            cycle[r, t] = c[(s + t) % p]
    return whole, period, cycle
