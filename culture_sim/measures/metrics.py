"""Measures of two behaviours (docs/measures.md): traces, shape disparity, action metrics.

A *behaviour* is an action array of shape ``(T, n)`` (one row per tick, one column per joint, in
degrees). Replayed from the outstretched state on its arm it gives a *trace*: the ``T + 1`` tip
positions, start point included (:func:`trace`). Every function here is pure: arrays and
lengths in, floats (or ``None`` for "does not apply") out.

- Traces and their shapes: :func:`trace`, :func:`trace_distance`, :func:`shape_disparity`,
  :func:`procrustes_disparity_2d` (and :func:`disparity_many` for many pairs at once);
- actions: :func:`action_codes`, :func:`action_identity`, :func:`levenshtein`,
  :func:`action_edit_distance`, :func:`distinct_actions`, :func:`dof_in_use`,
  :func:`replication_outcome`;
- the compiled traces the other measures share: :func:`trace_into`, :func:`trace_nb`,
  :func:`traces_nb`.

Implementation notes (see ``docs/measures.md``):

- Shape disparity is defined by :func:`scipy.spatial.procrustes` (:func:`shape_disparity`
  calls it). That call costs ~150 us, so the fidelity columns and the tradition classes use
  :func:`procrustes_disparity_2d`, the same quantity in closed form for planar traces
  (``1 - ||M||_F^2 - 2 |det M|`` with ``M = A^T B`` of the standardised traces); the tests check it
  against scipy.
- The Levenshtein distance is Hyyro's bit-parallel form of Myers' algorithm over Python
  integers (:func:`levenshtein`): ~15 us for two 72-action sequences against ~1 ms for the
  textbook dynamic programme, with no compiled dependency.
- Values that are mathematically zero are written ``0.0``, never ``-0.0`` (:func:`clean_float`).
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import lru_cache

import numba
import numpy as np
from scipy.spatial import procrustes

from ..rabit.correspondence import corresponding_joints

__all__ = [
    "TRADITION_THRESHOLD",
    "clean_float",
    "action_codes",
    "cos_sin_by_degree",
    "trace",
    "trace_distance",
    "standardise",
    "shape_disparity",
    "procrustes_disparity_2d",
    "disparity_many",
    "action_identity",
    "levenshtein",
    "action_edit_distance",
    "distinct_actions",
    "dof_in_use",
    "replication_outcome",
    "trace_into",
    "trace_nb",
    "traces_nb",
]

#: Two behaviours of arms with different joint counts are the same tradition when the
#: Procrustes disparity of their traces is below this (0 = same shape, 1 = unrelated).
TRADITION_THRESHOLD = 0.05


def clean_float(x: float) -> float:
    """A Python float with ``-0.0`` (and tiny negative round-off) written ``0.0``."""
    x = float(x)
    return 0.0 if abs(x) < 1e-15 else x


# --------------------------------------------------------------------------------------------
# Behaviours and traces
# --------------------------------------------------------------------------------------------
def action_codes(actions: np.ndarray, step: int = 10) -> np.ndarray:
    """One integer per action: ``sum_i (a_i / step + 1) 3^i`` over the last axis.

    Two actions of the same joint count are equal iff their codes are equal.

    Examples:
        >>> action_codes(np.array([[-10, -10], [0, 0], [10, 10]])).tolist()
        [0, 4, 8]
    """
    a = np.asarray(actions)
    digits = a // step + 1
    return digits @ (3 ** np.arange(a.shape[-1], dtype=np.int64))


@lru_cache(maxsize=64)
def _cos_sin(step: int) -> tuple[np.ndarray, np.ndarray]:
    k = np.deg2rad(np.arange(360 // step) * step)
    return np.cos(k), np.sin(k)


def cos_sin_by_degree(step: int) -> tuple[np.ndarray, np.ndarray]:
    """:func:`_cos_sin`'s values read at ``angle // step`` for every angle in ``[0, 360)``.

    The compiled traces index these by ``angle % 360`` (a constant divisor) instead of
    dividing by the step at every joint of every tick; the values are the same floats.
    """
    c, s = _cos_sin(step)
    k = np.arange(360) // step
    return c[k], s[k]


def trace(lengths: Sequence[float], actions: np.ndarray, step: int = 10) -> np.ndarray:
    """Tip positions of ``actions`` replayed from the outstretched state, start included.

    The state after tick ``t`` is ``S_t = (A_1 + ... + A_t) mod 360``; the tip is
    ``sum_i l_i (cos th_i, sin th_i)`` with ``th_i = s_1 + ... + s_i`` (App. A eq. 1). Angles go
    through a table of the step's multiples, so a still arm gives exactly equal points.

    Returns:
        Array of shape ``(T + 1, 2)``.

    Examples:
        >>> trace([10, 10], np.array([[90, 0], [0, 90]]), step=90).round(9).tolist()
        [[20.0, 0.0], [0.0, 20.0], [-10.0, 10.0]]
    """
    L = np.asarray(lengths, dtype=float)
    a = np.asarray(actions, dtype=np.int64).reshape(-1, L.size)
    states = np.empty((a.shape[0] + 1, L.size), dtype=np.int64)
    states[0] = 0
    np.cumsum(a, axis=0, out=states[1:])
    absolute = (np.cumsum(states, axis=1) % 360) // step
    c, s = _cos_sin(int(step))
    return np.stack([c[absolute] @ L, s[absolute] @ L], axis=-1)


def trace_distance(ta: np.ndarray, tb: np.ndarray) -> float:
    """Mean distance between corresponding tip positions of two traces, in length units.

    ``(1/T) sum_{t=1..T} |p_a(t) - p_b(t)|`` over the positions after each tick (the shared
    start point is left out); traces of different lengths are compared over the common ticks.
    0 means the same drawing in the same place.

    Examples:
        >>> trace_distance(np.array([[0, 0], [1, 0], [2, 0]]), np.array([[0, 0], [1, 1], [2, 3]]))
        2.0
    """
    n = min(len(ta), len(tb))
    if n < 2:
        return 0.0
    d = np.asarray(ta[1:n], dtype=float) - np.asarray(tb[1:n], dtype=float)
    return clean_float(np.sqrt(d[:, 0] ** 2 + d[:, 1] ** 2).mean())


def standardise(t: np.ndarray) -> np.ndarray | None:
    """Centred trace scaled to unit Frobenius norm; ``None`` for a single point (a still arm)."""
    c = t - t.mean(axis=0)
    norm = np.sqrt((c * c).sum())
    scale = max(1.0, float(np.abs(t).max()))
    if norm <= 1e-9 * scale:
        return None
    return c / norm


def _degenerate_disparity(a_still: bool, b_still: bool) -> float:
    # Two still arms draw the same (a dot); a dot and a drawing are as different as can be.
    return 0.0 if a_still and b_still else 1.0


def shape_disparity(ta: np.ndarray, tb: np.ndarray) -> float:
    """Procrustes disparity of two traces, in ``[0, 1]`` (:func:`scipy.spatial.procrustes`).

    Both traces are centred and scaled to unit norm, then the rotation (reflections included)
    and scale of ``tb`` that best fit ``ta`` are removed: ``d = sum |a_t - s R b_t|^2``. 0 means the
    same drawing up to position, angle, size and mirroring. Traces of different lengths are
    compared over their common points. A still arm (all points equal) has no shape: two still
    arms give 0.0, a still arm against a moving one 1.0.

    Examples:
        >>> square = np.array([[0, 0], [1, 0], [1, 1], [0, 1]])
        >>> shape_disparity(square, 3 * square[:, ::-1] + 5)  # mirrored, scaled and moved
        0.0
        >>> round(shape_disparity(square, np.array([[0, 0], [1, 0], [2, 0], [3, 0]])), 3)
        0.6
    """
    n = min(len(ta), len(tb))
    a, b = np.asarray(ta[:n], dtype=float), np.asarray(tb[:n], dtype=float)
    sa, sb = standardise(a), standardise(b)
    if sa is None or sb is None:
        return _degenerate_disparity(sa is None, sb is None)
    return clean_float(min(1.0, max(0.0, procrustes(a, b)[2])))


def procrustes_disparity_2d(ta: np.ndarray, tb: np.ndarray) -> float:
    """:func:`shape_disparity` of planar traces in closed form (~10x faster than scipy's).

    With ``A``, ``B`` the standardised traces and ``M = A^T B`` (2 x 2), the optimal fit leaves
    ``d = 1 - (s_1 + s_2)^2`` where ``s_i`` are the singular values of ``M``, and for a 2 x 2
    matrix ``(s_1 + s_2)^2 = ||M||_F^2 + 2 |det M|``.

    Examples:
        >>> square = np.array([[0, 0], [1, 0], [1, 1], [0, 1]])
        >>> line = np.array([[0, 0], [1, 0], [2, 0], [3, 0]])
        >>> bool(abs(procrustes_disparity_2d(square, line) - shape_disparity(square, line)) < 1e-12)
        True
    """
    n = min(len(ta), len(tb))
    sa = standardise(np.asarray(ta[:n], dtype=float))
    sb = standardise(np.asarray(tb[:n], dtype=float))
    if sa is None or sb is None:
        return _degenerate_disparity(sa is None, sb is None)
    m = sa.T @ sb
    d = 1.0 - (m * m).sum() - 2.0 * abs(m[0, 0] * m[1, 1] - m[0, 1] * m[1, 0])
    return clean_float(min(1.0, max(0.0, d)))


def disparity_many(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Closed-form disparities between standardised traces ``a`` (g, P, 2) and ``b`` (h, P, 2)."""
    m00, m01 = a[:, :, 0] @ b[:, :, 0].T, a[:, :, 0] @ b[:, :, 1].T  # four BLAS products
    m10, m11 = a[:, :, 1] @ b[:, :, 0].T, a[:, :, 1] @ b[:, :, 1].T
    d = 1.0 - (m00 * m00 + m01 * m01 + m10 * m10 + m11 * m11) - 2.0 * np.abs(m00 * m11 - m01 * m10)
    return np.clip(d, 0.0, 1.0)


# --------------------------------------------------------------------------------------------
# Actions
# --------------------------------------------------------------------------------------------
def action_identity(aa: np.ndarray, ab: np.ndarray) -> float | None:
    """Share of ticks whose actions are equal; ``None`` for different joint counts.

    ``(1/T) #{t : A_a(t) = A_b(t)}`` over the common ticks. 1 is a faithful replication.

    Examples:
        >>> a = np.array([[10, 0], [0, 10], [10, 0], [0, 10]])
        >>> action_identity(a, a), action_identity(a, np.roll(a, 1, axis=0))
        (1.0, 0.0)
        >>> action_identity(a, np.zeros((4, 3))) is None
        True
    """
    aa, ab = np.asarray(aa), np.asarray(ab)
    if aa.shape[1] != ab.shape[1]:
        return None
    n = min(len(aa), len(ab))
    if n == 0:
        return None
    return clean_float(np.all(aa[:n] == ab[:n], axis=1).mean())


def levenshtein(a: Sequence, b: Sequence) -> int:
    """Levenshtein distance (unit insertions, deletions, substitutions) of two sequences.

    Bit-parallel (Myers 1999, in Hyyro's 2001 formulation): one column of the dynamic
    programme per element of ``b``, held as bit vectors of ``len(a)`` bits in Python integers.
    Elements must be hashable.

    Examples:
        >>> levenshtein("kitten", "sitting"), levenshtein([1, 2, 3], [1, 2]), levenshtein([], [4])
        (3, 1, 1)
    """
    m = len(a)
    if m == 0:
        return len(b)
    if len(b) == 0:
        return m
    peq: dict = {}
    for i, c in enumerate(a):
        peq[c] = peq.get(c, 0) | (1 << i)
    full = (1 << m) - 1
    top = 1 << (m - 1)
    pv, mv, score = full, 0, m
    for c in b:
        eq = peq.get(c, 0)
        xv = eq | mv
        xh = ((((eq & pv) + pv) & full) ^ pv) | eq
        ph = mv | (~(xh | pv) & full)
        mh = pv & xh
        if ph & top:
            score += 1
        elif mh & top:
            score -= 1
        ph = ((ph << 1) | 1) & full
        mh = (mh << 1) & full
        pv = mh | (~(xv | ph) & full)
        mv = ph & xv
    return score


def action_edit_distance(aa: np.ndarray, ab: np.ndarray, step: int = 10) -> float:
    """Levenshtein distance between two action sequences over the longer length, in ``[0, 1]``.

    ``lev(A_a, A_b) / max(T_a, T_b)``, two actions being equal symbols when they are equal. For
    arms of different joint counts, each action is posed as a state (as the action metric does,
    docs/alice.md §3) and read at the corresponding joints
    (:func:`~culture_sim.rabit.correspondence.corresponding_joints`): the symbols are the
    absolute angles ``a_1 + ... + a_j`` of the corresponding joints ``j``. So the 6-joint
    ``[0, 0, 10, 0, 0, 0]`` (joints 2, 4, 6 at 0, 10, 10 degrees) equals the 3-joint
    ``[0, 10, 0]`` (0, 10, 10): the same posture at the corresponding joints. For equal joint
    counts this is plain action equality.

    Examples:
        >>> a = np.array([[10, 0], [0, 10]] * 3)
        >>> action_edit_distance(a, a), round(action_edit_distance(a, np.roll(a, 1, axis=0)), 3)
        (0.0, 0.333)
        >>> action_edit_distance(np.array([[0, 10, 0]]), np.array([[0, 0, 10, 0, 0, 0]]))
        0.0
        >>> action_edit_distance(np.array([[0, 10, 0]]), np.array([[0, 10, 0, 0, 0, 0]]))
        1.0
    """
    aa, ab = np.asarray(aa), np.asarray(ab)
    longest = max(len(aa), len(ab))
    if longest == 0:
        return 0.0
    if aa.shape[1] == ab.shape[1]:
        if aa.shape == ab.shape and np.array_equal(aa, ab):
            return 0.0
        ca = action_codes(aa, step).tolist()
        cb = action_codes(ab, step).tolist()
    else:
        ia, ib = corresponding_joints(aa.shape[1], ab.shape[1])
        pa = np.cumsum(aa, axis=1)[:, ia]
        pb = np.cumsum(ab, axis=1)[:, ib]
        if pa.shape == pb.shape and np.array_equal(pa, pb):
            return 0.0
        _, inv = np.unique(np.concatenate([pa, pb]), axis=0, return_inverse=True)
        inv = inv.ravel().tolist()
        ca, cb = inv[: len(pa)], inv[len(pa) :]
    return clean_float(levenshtein(ca, cb) / longest)


def distinct_actions(actions: np.ndarray) -> int:
    """Number of different actions in a behaviour (the paper's "only two different actions").

    Examples:
        >>> distinct_actions(np.array([[10, 0], [0, 10], [10, 0]]))
        2
    """
    a = np.asarray(actions)
    return int(len(np.unique(a, axis=0))) if a.size else 0


def dof_in_use(actions: np.ndarray) -> int:
    """Number of joints that move at least once in a behaviour (its degrees of freedom in use).

    Examples:
        >>> dof_in_use(np.array([[10, 0, 0, 0, 0, 0], [0, 0, 10, 0, 0, 0]]))
        2
    """
    a = np.asarray(actions)
    return int(np.any(a != 0, axis=0).sum()) if a.size else 0


def replication_outcome(
    action_identity_to_origin: float | None,
    shape_disparity_to_origin: float | None,
    distinct_origin: int | None = None,
    distinct_last: int | None = None,
    dof_origin: int | None = None,
    dof_last: int | None = None,
    threshold: float = TRADITION_THRESHOLD,
) -> str:
    """Name what a chain did to a behaviour (docs/measures.md): faithful, variation, simplification.

    ``faithful`` when ``action_identity = 1`` against the origin; ``simplification`` when the
    last behaviour uses fewer distinct actions or fewer joints than the origin; ``variation``
    when the shape disparity stays below ``threshold`` but the actions differ; ``divergence``
    otherwise.

    Examples:
        >>> replication_outcome(1.0, 0.0), replication_outcome(0.5, 0.01)
        ('faithful', 'variation')
        >>> replication_outcome(None, 0.3, dof_origin=4, dof_last=3)
        'simplification'
    """
    if action_identity_to_origin is not None and action_identity_to_origin >= 1.0:
        return "faithful"
    if (
        distinct_origin is not None
        and distinct_last is not None
        and distinct_last < distinct_origin
    ) or (dof_origin is not None and dof_last is not None and dof_last < dof_origin):
        return "simplification"
    if shape_disparity_to_origin is not None and shape_disparity_to_origin < threshold:
        return "variation"
    return "divergence"


# --------------------------------------------------------------------------------------------
# Compiled traces
# --------------------------------------------------------------------------------------------
@numba.njit(cache=True, inline="always")
def trace_into(lengths, actions, cos_d, sin_d, state, out):  # pragma: no cover - compiled
    """The tip positions of ``actions`` ``(T, n)`` over ``lengths`` ``(n,)`` into ``out``.

    ``out`` is ``(T + 1, 2)``, start included; ``actions`` of any integer type; ``cos_d``,
    ``sin_d``: by degree (:func:`cos_sin_by_degree`); ``state``: an int64 scratch row of at
    least ``n``.
    """
    T, n = actions.shape
    for j in range(n):
        state[j] = 0
    for t in range(T + 1):
        if t > 0:
            for j in range(n):
                state[j] += actions[t - 1, j]
        ang = 0
        x = 0.0
        y = 0.0
        for j in range(n):
            ang += state[j]
            k = ang % 360
            x += lengths[j] * cos_d[k]
            y += lengths[j] * sin_d[k]
        out[t, 0] = x
        out[t, 1] = y


@numba.njit(cache=True)
def trace_nb(lengths, actions, cos_d, sin_d):  # pragma: no cover - compiled
    """The trace of ``actions`` ``(T, n)`` over ``lengths`` ``(n,)``: :func:`trace`, compiled."""
    out = np.empty((actions.shape[0] + 1, 2))
    trace_into(lengths, actions, cos_d, sin_d, np.zeros(actions.shape[1], np.int64), out)
    return out


@numba.njit(cache=True)
def traces_nb(lengths, beh, nj, T, cos_d, sin_d):  # pragma: no cover - compiled
    """Traces of many rows: row ``a``'s (of its first ``T[a]`` actions over its ``nj[a]`` joints).

    Returns ``out`` ``(A, Tmax + 1, 2)`` with row ``a``'s trace in ``out[a, : T[a] + 1]``.
    """
    out = np.zeros((beh.shape[0], beh.shape[1] + 1, 2))
    state = np.zeros(beh.shape[2], dtype=np.int64)
    for a in range(beh.shape[0]):
        n, U = nj[a], T[a]
        if n > 0:
            trace_into(lengths[a, :n], beh[a, :U, :n], cos_d, sin_d, state, out[a, : U + 1])
    return out
