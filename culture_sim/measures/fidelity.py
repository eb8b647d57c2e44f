"""Measures of replication, variation and emergence (docs/measures.md), as pure functions.

A *behaviour* is an action array of shape ``(T, n)`` (one row per tick, one column per joint, in
degrees). Replayed from the outstretched state on its arm it gives a *trace*: the ``T + 1`` tip
positions, start point included (:func:`trace`). Every function here is pure: arrays and
lengths in, floats (or ``None`` for "does not apply") out.

Per agent and exposure (the ``*_to_model`` / ``*_to_origin`` columns of ``exposures.csv``):
:func:`trace_distance`, :func:`shape_disparity`, :func:`action_identity`,
:func:`action_edit_distance`, :func:`distinct_actions`, :func:`dof_in_use`, all together in
:func:`fidelity` (the fast path the model calls once per agent and exposure).

Per run (``runs.csv``): :class:`ConvergenceDetector` (streaming) / :func:`converged_tick`
(offline) for ``converged_tick``; :func:`behaviour_classes` and :func:`emergence` for
``traditions``, ``diversity_shannon``, ``diversity_simpson`` and ``consensus``.

Across replicates: :func:`diversity_over_runs`.

Implementation notes (see ``docs/measures.md``):

- Shape disparity is defined by :func:`scipy.spatial.procrustes` (:func:`shape_disparity`
  calls it). That call costs ~150 us, so :func:`fidelity` and the tradition classes use
  :func:`procrustes_disparity_2d`, the same quantity in closed form for planar traces
  (``1 - ||M||_F^2 - 2 |det M|`` with ``M = A^T B`` of the standardised traces); the tests check it
  against scipy.
- The Levenshtein distance is Hyyro's bit-parallel form of Myers' algorithm over Python
  integers (:func:`levenshtein`): ~15 us for two 72-action sequences against ~1 ms for the
  textbook dynamic programme, with no compiled dependency.
- Values that are mathematically zero are written ``0.0``, never ``-0.0``.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from functools import lru_cache

import numba
import numpy as np

from ..rabit.correspondence import corresponding_joints

__all__ = [
    "FIDELITY_COLUMNS",
    "EMERGENCE_COLUMNS",
    "TRADITION_THRESHOLD",
    "action_codes",
    "trace",
    "trace_distance",
    "shape_disparity",
    "procrustes_disparity_2d",
    "action_identity",
    "levenshtein",
    "action_edit_distance",
    "distinct_actions",
    "dof_in_use",
    "replication_outcome",
    "fidelity",
    "ConvergenceDetector",
    "converged_tick",
    "minimal_period",
    "cyclic_key",
    "cycle_key",
    "behaviour_classes",
    "diversity_shannon",
    "diversity_simpson",
    "consensus",
    "emergence",
    "diversity_over_runs",
    "tradition_survival",
]

#: The fidelity columns of ``exposures.csv``, in contract order.
FIDELITY_COLUMNS = (
    "trace_distance_to_model",
    "shape_disparity_to_model",
    "action_identity_to_model",
    "trace_distance_to_origin",
    "shape_disparity_to_origin",
    "action_identity_to_origin",
    "action_edit_distance_to_origin",
)

#: The emergence columns of ``runs.csv`` (besides ``converged_tick``).
EMERGENCE_COLUMNS = ("traditions", "diversity_shannon", "diversity_simpson", "consensus")

#: Two behaviours of arms with different joint counts are the same tradition when the
#: Procrustes disparity of their traces is below this (0 = same shape, 1 = unrelated).
TRADITION_THRESHOLD = 0.05

_EPS = 1e-12


def _clean(x: float) -> float:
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
    return _clean(np.sqrt(d[:, 0] ** 2 + d[:, 1] ** 2).mean())


def _standardise(t: np.ndarray) -> np.ndarray | None:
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
    sa, sb = _standardise(a), _standardise(b)
    if sa is None or sb is None:
        return _degenerate_disparity(sa is None, sb is None)
    from scipy.spatial import procrustes  # here: 0.2 s of import that most runs never use

    return _clean(min(1.0, max(0.0, procrustes(a, b)[2])))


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
    sa = _standardise(np.asarray(ta[:n], dtype=float))
    sb = _standardise(np.asarray(tb[:n], dtype=float))
    if sa is None or sb is None:
        return _degenerate_disparity(sa is None, sb is None)
    m = sa.T @ sb
    d = 1.0 - (m * m).sum() - 2.0 * abs(m[0, 0] * m[1, 1] - m[0, 1] * m[1, 0])
    return _clean(min(1.0, max(0.0, d)))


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
    return _clean(np.all(aa[:n] == ab[:n], axis=1).mean())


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
    return _clean(levenshtein(ca, cb) / longest)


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
# Per agent and exposure: the model's entry point
# --------------------------------------------------------------------------------------------
@numba.njit(cache=True, inline="always")
def trace_into(lengths, actions, cos_d, sin_d, state, out):  # pragma: no cover - compiled
    # the tip positions of actions (T, n) (any integer type) over lengths (n,) into out
    # (T + 1, 2), start included; cos_d, sin_d: by degree (cos_sin_by_degree); state: an
    # int64 scratch row of at least n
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
def _trace_nb(lengths, actions, cos_d, sin_d):  # pragma: no cover - compiled
    out = np.empty((actions.shape[0] + 1, 2))
    trace_into(lengths, actions, cos_d, sin_d, np.zeros(actions.shape[1], np.int64), out)
    return out


@numba.njit(cache=True)
def _pair_nb(ta, tb):  # pragma: no cover - compiled
    """(trace_distance, shape disparity) of two traces: the same rules as the numpy versions."""
    n = min(ta.shape[0], tb.shape[0])
    dist = 0.0
    for t in range(1, n):
        dx = ta[t, 0] - tb[t, 0]
        dy = ta[t, 1] - tb[t, 1]
        dist += np.sqrt(dx * dx + dy * dy)
    dist = dist / (n - 1) if n > 1 else 0.0
    ma = np.zeros(2)
    mb = np.zeros(2)
    sa = 1.0
    sb = 1.0
    for t in range(n):
        for k in range(2):
            ma[k] += ta[t, k]
            mb[k] += tb[t, k]
            sa = max(sa, abs(ta[t, k]))
            sb = max(sb, abs(tb[t, k]))
    ma /= n
    mb /= n
    na = 0.0
    nb = 0.0
    m = np.zeros((2, 2))
    for t in range(n):
        ax, ay = ta[t, 0] - ma[0], ta[t, 1] - ma[1]
        bx, by = tb[t, 0] - mb[0], tb[t, 1] - mb[1]
        na += ax * ax + ay * ay
        nb += bx * bx + by * by
        m[0, 0] += ax * bx
        m[0, 1] += ax * by
        m[1, 0] += ay * bx
        m[1, 1] += ay * by
    na = np.sqrt(na)
    nb = np.sqrt(nb)
    still_a = na <= 1e-9 * sa
    still_b = nb <= 1e-9 * sb
    if still_a or still_b:
        return dist, 0.0 if (still_a and still_b) else 1.0
    m /= na * nb
    d = (
        1.0
        - (m[0, 0] ** 2 + m[0, 1] ** 2 + m[1, 0] ** 2 + m[1, 1] ** 2)
        - 2.0 * abs(m[0, 0] * m[1, 1] - m[0, 1] * m[1, 0])
    )
    return dist, min(1.0, max(0.0, d))


@numba.njit(cache=True)
def _lev_nb(a, b):  # pragma: no cover - compiled
    # levenshtein's bit-parallel columns, the bit vectors of len(a) bits held in 64-bit
    # words; the addition's carry and the shifted-out bits pass from each word to the next
    # (bits beyond len(a) in the last word take any values: nothing flows down from them)
    if a.shape[0] > b.shape[0]:  # the shorter one as the bit vectors: fewer words
        a, b = b, a
    m, n = a.shape[0], b.shape[0]
    if m == 0:
        return n
    if n == 0:
        return m
    words = (m + 63) // 64
    one, zero = np.uint64(1), np.uint64(0)
    # peq[s, w]: where the s-th distinct element of a stands, word by word
    order = np.argsort(a)
    sym = np.empty(m, dtype=np.int64)
    distinct = np.empty(m, dtype=a.dtype)
    k = -1
    for r in range(m):
        i = order[r]
        if k < 0 or a[i] != distinct[k]:
            k += 1
            distinct[k] = a[i]
        sym[i] = k
    distinct = distinct[: k + 1]
    peq = np.zeros((k + 1, words), dtype=np.uint64)
    for i in range(m):
        peq[sym[i], i // 64] |= one << np.uint64(i % 64)
    at = np.searchsorted(distinct, b)  # where each element of b stands among them
    pv = np.full(words, ~zero, dtype=np.uint64)
    mv = np.zeros(words, dtype=np.uint64)
    top = one << np.uint64((m - 1) % 64)
    last = words - 1
    score = m
    for j in range(n):
        s = at[j]
        found = s < distinct.shape[0] and distinct[s] == b[j]
        carry, ph_in, mh_in = zero, one, zero  # ph_in: the top row's +1 (D[0, j] = j)
        for w in range(words):
            eq = peq[s, w] if found else zero
            p, q = pv[w], mv[w]
            xv = eq | q
            x = eq & p
            t = x + p
            c1 = t < x
            t2 = t + carry
            carry = one if (c1 or t2 < t) else zero
            xh = (t2 ^ p) | eq
            ph = q | ~(xh | p)
            mh = p & xh
            if w == last:
                if ph & top:
                    score += 1
                elif mh & top:
                    score -= 1
            ph_out, mh_out = ph >> np.uint64(63), mh >> np.uint64(63)
            ph = (ph << one) | ph_in
            mh = (mh << one) | mh_in
            ph_in, mh_in = ph_out, mh_out
            pv[w] = mh | ~(xv | ph)
            mv[w] = ph & xv
    return score


def _fast_trace(lengths, actions, step) -> np.ndarray:
    c, s = cos_sin_by_degree(int(step))
    return _trace_nb(
        np.asarray(lengths, dtype=float), np.ascontiguousarray(actions, dtype=np.int64), c, s
    )


@lru_cache(maxsize=1024)
def _cached_trace(lengths: tuple, step: int, shape: tuple, data: bytes) -> np.ndarray:
    t = _fast_trace(lengths, np.frombuffer(data, dtype=np.int64).reshape(shape), step)
    t.setflags(write=False)
    return t


def _origin_trace(lengths, actions, step) -> np.ndarray:
    a = np.ascontiguousarray(actions, dtype=np.int64)
    return _cached_trace(tuple(float(x) for x in lengths), int(step), a.shape, a.tobytes())


def _edit_distance_fast(aa: np.ndarray, ab: np.ndarray, step: int) -> float:
    longest = max(len(aa), len(ab))
    if longest == 0:
        return 0.0
    if aa.shape[1] != ab.shape[1]:
        ia, ib = corresponding_joints(aa.shape[1], ab.shape[1])
        aa = np.cumsum(aa, axis=1)[:, ia]
        ab = np.cumsum(ab, axis=1)[:, ib]
    if aa.shape == ab.shape and np.array_equal(aa, ab):
        return 0.0
    # entries are multiples of step in [-off step, off step]: digits 0 .. 2 off, base 2 off + 1
    off = int(max(np.abs(aa).max(initial=0), np.abs(ab).max(initial=0))) // step
    base = 2 * off + 1
    w = base ** np.arange(aa.shape[1], dtype=np.int64)
    ca = (aa // step + off) @ w
    cb = (ab // step + off) @ w
    return _clean(_lev_nb(ca, cb) / longest)


@numba.njit(cache=True)
def _edit_nb(aa, ab, ia, ib, step):  # pragma: no cover - compiled
    # _edit_distance_fast's Levenshtein distance (not yet divided by the longer length) of
    # (T, na) and (U, nb) actions; ia, ib: the corresponding joints when na != nb
    if aa.shape[1] != ab.shape[1]:  # absolute angles of the corresponding joints
        xa = np.empty((aa.shape[0], ia.size), dtype=np.int64)
        xb = np.empty((ab.shape[0], ib.size), dtype=np.int64)
        acc = np.zeros(max(aa.shape[1], ab.shape[1]), dtype=np.int64)
        for x, a, idx in ((xa, aa, ia), (xb, ab, ib)):
            for t in range(a.shape[0]):
                run = 0
                for j in range(a.shape[1]):
                    run += a[t, j]
                    acc[j] = run
                for q in range(idx.size):
                    x[t, q] = acc[idx[q]]
    else:
        xa, xb = aa, ab
    if xa.shape == xb.shape:
        equal = True
        for t in range(xa.shape[0]):
            for q in range(xa.shape[1]):
                if xa[t, q] != xb[t, q]:
                    equal = False
                    break
            if not equal:
                break
        if equal:
            return 0
    off = 0
    for x in (xa, xb):
        for t in range(x.shape[0]):
            for q in range(x.shape[1]):
                off = max(off, abs(x[t, q]))
    off //= step
    base = 2 * off + 1
    # one code per tick: the angles as digits 0 .. 2 off in base 2 off + 1 (element by
    # element: no temporary arrays per row)
    ca = np.zeros(xa.shape[0], dtype=np.int64)
    cb = np.zeros(xb.shape[0], dtype=np.int64)
    for c, x in ((ca, xa), (cb, xb)):
        for t in range(x.shape[0]):
            acc = 1
            for q in range(x.shape[1]):
                c[t] += (x[t, q] // step + off) * acc
                acc *= base
    return _lev_nb(ca, cb)


@numba.njit(cache=True)
def traces_nb(lengths, beh, nj, T, cos_d, sin_d):  # pragma: no cover - compiled
    # row a's trace (_trace_nb of its first T[a] actions over its nj[a] joints) in
    # out[a, : T[a] + 1]
    out = np.zeros((beh.shape[0], beh.shape[1] + 1, 2))
    state = np.zeros(beh.shape[2], dtype=np.int64)
    for a in range(beh.shape[0]):
        n, U = nj[a], T[a]
        if n > 0:
            trace_into(lengths[a, :n], beh[a, :U, :n], cos_d, sin_d, state, out[a, : U + 1])
    return out


@numba.njit(cache=True)
def _compare_nb(beh, nj, traces, ref, ref_nj, ref_traces, ref_T, which, corr, step, edit):
    # pragma: no cover - compiled
    # per row a with which[a] >= 0, against reference r = which[a] (fidelity's compare):
    # trace distance, shape disparity, action identity (nan across joint counts), edit
    # distance count (corr[n, rn]: the corresponding joints' indices of n and rn joints);
    # traces, ref_traces: each row's and each reference's trace (traces_nb), made once
    # for all the comparisons they enter
    A, T = beh.shape[0], beh.shape[1]
    out = np.full((A, 4), np.nan)
    for a in range(A):
        r = which[a]
        if r < 0:
            continue
        n, rn, U = nj[a], ref_nj[r], ref_T[r]
        mine, other = beh[a, :, :n], ref[r, :U, :rn]
        dist, disp = _pair_nb(traces[a, : T + 1], ref_traces[r, : U + 1])
        out[a, 0], out[a, 1] = dist, disp
        common = min(T, U)
        if n == rn and common > 0:
            same = 0
            for t in range(common):  # element by element: no array per tick
                equal = True
                for j in range(n):
                    if mine[t, j] != other[t, j]:
                        equal = False
                        break
                same += equal
            out[a, 2] = same / common
        k = min(n, rn)
        if edit:
            out[a, 3] = _edit_nb(mine, other, corr[n, rn, 0, :k], corr[n, rn, 1, :k], step)
    return out


def _correspondences(n_a: np.ndarray, n_b: np.ndarray) -> np.ndarray:
    """``corr[n, m]``: the corresponding joints of an n- and an m-joint arm (padded)."""
    hi_a, hi_b = int(n_a.max(initial=0)), int(n_b.max(initial=0))
    corr = np.zeros((hi_a + 1, hi_b + 1, 2, max(1, min(hi_a, hi_b))), dtype=np.int64)
    for n, k in set(zip(n_a.tolist(), n_b.tolist(), strict=True)):
        if n and k:
            ia, ib = corresponding_joints(n, k)
            corr[n, k, 0, : ia.size], corr[n, k, 1, : ib.size] = ia, ib
    return corr


def _column(x: np.ndarray) -> list:
    """Values as Python floats (:func:`_clean`), ``None`` where nan."""
    x = np.where(np.abs(x) < 1e-15, 0.0, x)
    return [None if v != v else v for v in x.tolist()]


def fidelity_columns(
    behaviours: np.ndarray,
    n_joints: np.ndarray,
    lengths: np.ndarray,
    models: np.ndarray,
    model_joints: np.ndarray,
    model_lengths: np.ndarray,
    origin_of: np.ndarray,
    origins: Sequence[tuple[Sequence[float], np.ndarray]],
    step: int = 10,
) -> dict[str, list]:
    """:func:`fidelity` of many agent x exposure rows at once, column by column.

    Args:
        behaviours: ``(A, T, nmax)`` actions (columns beyond an arm's joints are ignored).
        n_joints: ``(A,)`` their joint counts.
        lengths: ``(A, nmax)`` their segment lengths.
        models: ``(A, U, mmax)`` what each row observed, aligned tick by tick.
        model_joints: ``(A,)`` the model's joint counts, 0 where a row has no model.
        model_lengths: ``(A, mmax)`` the model's segment lengths.
        origin_of: ``(A,)`` index of each row's origin in ``origins``, -1 for none.
        origins: The origin demonstrators' ``(lengths, actions)``.
        step: Joint angle step in degrees.

    Returns:
        ``{column: [value per row]}`` for :data:`FIDELITY_COLUMNS`, as :func:`fidelity` gives.
    """
    beh = np.ascontiguousarray(behaviours, dtype=np.int64)
    A, T = beh.shape[:2]
    nj = np.asarray(n_joints, dtype=np.int64)
    L = np.ascontiguousarray(lengths, dtype=float)
    cos_d, sin_d = cos_sin_by_degree(int(step))
    out: dict[str, list] = {}
    # to the model: row a against models[a]
    mj = np.asarray(model_joints, dtype=np.int64)
    which = np.where(mj > 0, np.arange(A), -1)
    traces = traces_nb(L, beh, nj, np.full(A, T, dtype=np.int64), cos_d, sin_d)
    seen = np.ascontiguousarray(models, dtype=np.int64)
    seen_T = np.full(A, seen.shape[1], dtype=np.int64)
    ml = np.ascontiguousarray(model_lengths, dtype=float)
    got = _compare_nb(
        beh,
        nj,
        traces,
        seen,
        mj,
        traces_nb(ml, seen, mj, seen_T, cos_d, sin_d),
        seen_T,
        which,
        _correspondences(nj, mj),
        int(step),
        False,
    )
    for c, col in enumerate(("trace_distance", "shape_disparity", "action_identity")):
        out[f"{col}_to_model"] = _column(got[:, c])
    # to the origin: the origins stacked (each its own length), row a against origin_of[a]
    R = len(origins)
    rn = np.array([np.shape(a)[1] for _, a in origins], dtype=np.int64)
    rT = np.array([len(a) for _, a in origins], dtype=np.int64)
    ref = np.zeros((R, int(rT.max(initial=0)), int(rn.max(initial=0))), dtype=np.int64)
    rL = np.zeros((R, int(rn.max(initial=0))))
    for r, (lg, a) in enumerate(origins):
        ref[r, : rT[r], : rn[r]] = a
        rL[r, : rn[r]] = lg
    which = np.asarray(origin_of, dtype=np.int64)
    got = _compare_nb(
        beh,
        nj,
        traces,
        ref,
        rn,
        traces_nb(rL, ref, rn, rT, cos_d, sin_d),
        rT,
        which,
        _correspondences(nj, np.where(which >= 0, rn[which], 0) if R else np.zeros(A, int)),
        int(step),
        True,
    )
    for c, col in enumerate(("trace_distance", "shape_disparity", "action_identity")):
        out[f"{col}_to_origin"] = _column(got[:, c])
    longest = np.maximum(T, rT[which]) if R else np.zeros(A)
    edit = np.where(longest > 0, got[:, 3] / np.maximum(longest, 1), 0.0)
    out["action_edit_distance_to_origin"] = _column(np.where(which >= 0, edit, np.nan))
    return {c: out[c] for c in FIDELITY_COLUMNS}


def fidelity(
    behaviour: np.ndarray,
    lengths: Sequence[float],
    model_behaviour: np.ndarray | None,
    model_lengths: Sequence[float] | None,
    origin_behaviour: np.ndarray | None,
    origin_lengths: Sequence[float] | None,
    step: int = 10,
) -> dict:
    """The seven ``*_to_model`` / ``*_to_origin`` columns of one agent x exposure.

    Args:
        behaviour: The agent's actions in the exposure, ``(T, n)``.
        lengths: Its segment lengths during the exposure.
        model_behaviour: What it observed, aligned tick by tick (``None``: no model).
        model_lengths: The model's segment lengths.
        origin_behaviour: The origin demonstrator's script, aligned by the lag (``None``: no
            origin, e.g. in rings).
        origin_lengths: The origin's segment lengths.
        step: Joint angle step in degrees.

    Returns:
        ``{column: value}`` for :data:`FIDELITY_COLUMNS`; ``None`` where a measure does not
        apply (no reference, or ``action_identity`` across joint counts).

    Examples:
        >>> a = np.array([[10, 0, 0], [0, 10, 0]] * 36)
        >>> row = fidelity(a, (20, 20, 20), a, (20, 20, 20), a, (20, 20, 20))
        >>> row["action_identity_to_origin"], row["shape_disparity_to_model"]
        (1.0, 0.0)
    """
    b = np.asarray(behaviour, dtype=np.int64)
    if model_behaviour is None:
        seen, mj, mL = np.zeros((1, 0, 1), dtype=np.int64), [0], np.zeros((1, 1))
    else:
        seen = np.asarray(model_behaviour, dtype=np.int64)[None]
        mj, mL = [seen.shape[2]], np.asarray(model_lengths, dtype=float)[None]
    cols = fidelity_columns(
        b[None],
        [b.shape[1]],
        np.asarray(lengths, dtype=float)[None],
        seen,
        mj,
        mL,
        [-1 if origin_behaviour is None else 0],
        [] if origin_behaviour is None else [(origin_lengths, origin_behaviour)],
        step,
    )
    return {c: v[0] for c, v in cols.items()}


# --------------------------------------------------------------------------------------------
# Convergence
# --------------------------------------------------------------------------------------------
class ConvergenceDetector:
    """Streaming ``converged_tick``: the first tick from which every agent is periodic.

    Agent ``i`` is *periodic with period p from tick s* up to tick ``t`` when
    ``x_i(u) = x_i(u - p)`` for every ``s + p <= u <= t``. The run has converged at ``c`` when
    every agent is periodic with some period ``p <= max_period`` from ``c`` (or earlier) for at
    least ``window`` ticks, i.e. through tick ``c + window - 1``; ``converged_tick`` is the first
    such ``c`` and stays ``None`` when that never happens.

    Feed blocks of consecutive ticks with :meth:`update` (one integer code per agent and tick,
    e.g. :func:`action_codes`). Per period it keeps the start of the current periodic stretch
    of each agent, so memory is ``O(max_period x agents)`` whatever the run length. Longer
    windows given in ``also`` are followed in the same pass: :attr:`ticks` maps each window
    length to its first tick (``stable_tick`` is the window of ``stable_for`` exposures).

    Examples:
        >>> d = ConvergenceDetector(n_agents=2, max_period=2, window=4)
        >>> d.update(0, np.array([[5, 1], [6, 2], [7, 1], [7, 2], [7, 1], [7, 2], [7, 1]]))
        >>> d.converged_tick
        2
    """

    def __init__(
        self, n_agents: int, max_period: int = 1, window: int = 72, also: Sequence[int] = ()
    ):
        if max_period < 1 or window < 1 or any(w < 1 for w in also):
            raise ValueError("max_period and window must be >= 1")
        self.n, self.P, self.window = int(n_agents), int(max_period), int(window)
        #: First tick of stability for each window length (``window`` and ``also``).
        self.ticks: dict[int, int | None] = dict.fromkeys(sorted({self.window, *map(int, also)}))
        self._hist = np.zeros((0, self.n), dtype=np.int64)  # last <= P codes, oldest first
        self._since = np.zeros((self.P, self.n), dtype=np.int64)
        self._t_first: int | None = None
        self._t_next: int | None = None
        self.converged_tick: int | None = None

    def update(self, t0: int, codes: np.ndarray) -> None:
        """Feed the codes of ticks ``t0 .. t0 + len(codes) - 1`` (shape ``(B, n_agents)``)."""
        if all(v is not None for v in self.ticks.values()) or self.n == 0:
            return  # (no agents: reshape(-1, 0) of an empty block would raise)
        codes = np.asarray(codes, dtype=np.int64).reshape(-1, self.n)
        B = len(codes)
        if B == 0:
            return
        if self._t_next is not None and t0 != self._t_next:
            raise ValueError(f"blocks must be consecutive: expected tick {self._t_next}, got {t0}")
        if self._t_first is None:
            self._t_first = t0
            self._windows = np.array(list(self.ticks), dtype=np.int64)
            self._found = np.full(len(self._windows), -1, dtype=np.int64)
        _convergence_nb(
            t0, codes, self._hist, self._since, self._t_first, self._windows, self._found
        )
        for w, found in zip(self._windows.tolist(), self._found.tolist(), strict=True):
            self.ticks[w] = None if found < 0 else found
        self.converged_tick = self.ticks[self.window]
        if B >= self.P:
            self._hist = codes[B - self.P :].copy()
        else:
            self._hist = np.concatenate([self._hist, codes])[-self.P :]
        self._t_next = t0 + B


@numba.njit(cache=True)
def _convergence_nb(t0, codes, hist, since, t_first, windows, found):  # pragma: no cover
    """One block of :meth:`ConvergenceDetector.update`, tick by tick.

    ``since[p - 1, a]``: where agent ``a``'s current ``p``-periodic stretch starts (updated
    in place); ``found[w]``: the first tick of window ``windows[w]`` (-1: not yet; set here).
    A stretch breaks at ``t`` when ``x(t) != x(t - p)``, and can start again at
    ``t - p + 1`` (never before ``t_first``); at a tick where no earlier tick ``t - p`` was
    seen, the relation counts as broken.
    """
    B, n = codes.shape
    h = hist.shape[0]
    P = since.shape[0]
    best = np.empty(n, dtype=np.int64)
    for k in range(B):
        t = t0 + k
        for a in range(n):
            x = codes[k, a]
            low = since[0, a]
            for p in range(1, P + 1):
                r = h + k - p  # row of tick t - p in hist + codes
                ok = False
                if r >= 0:
                    ok = x == (hist[r, a] if r < h else codes[r - h, a])
                if not ok:
                    start = max(t - p + 1, t_first)
                    if start > since[p - 1, a]:
                        since[p - 1, a] = start
                if p == 1 or since[p - 1, a] < low:
                    low = since[p - 1, a]
            best[a] = low
        for w in range(windows.shape[0]):
            if found[w] >= 0:
                continue
            done = True
            latest = best[0]
            for a in range(n):
                if t - best[a] + 1 < windows[w]:
                    done = False
                    break
                if best[a] > latest:
                    latest = best[a]
            if done:
                found[w] = latest


def converged_tick(
    codes: np.ndarray, max_period: int = 1, window: int = 72, t0: int = 0
) -> int | None:
    """Offline :class:`ConvergenceDetector` over a whole ``(ticks, agents)`` code array.

    Examples:
        >>> converged_tick(np.array([[1], [2], [3], [3], [3]]), window=3)
        2
        >>> converged_tick(np.array([[1], [2], [1], [2]]), max_period=1, window=3) is None
        True
    """
    codes = np.asarray(codes)
    d = ConvergenceDetector(codes.shape[1] if codes.ndim == 2 else 1, max_period, window)
    d.update(t0, codes)
    return d.converged_tick


# --------------------------------------------------------------------------------------------
# Traditions and diversity
# --------------------------------------------------------------------------------------------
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


def _rotation_linear(c: list) -> int:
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


def _min_rotation(c: np.ndarray) -> np.ndarray:
    """The lexicographically smallest rotation of a non-negative integer sequence."""
    T = len(c)
    if T <= 1:
        return c
    if T > _SQUARE_MAX:
        return np.roll(c, -_rotation_linear(np.asarray(c).tolist()))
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
    return (int(a.shape[1]) if a.ndim == 2 else 0, tuple(_min_rotation(c).tolist()))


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
    return (int(a.shape[1]), tuple(_min_rotation(c[:p]).tolist()))


@numba.njit(cache=True)
def _least_rotation_nb(c, n):  # pragma: no cover - compiled
    # start of the lexicographically smallest rotation of c[:n] (two-pointer minimum
    # expression, O(n)): the rotation _min_rotation returns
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
def _rotation_keys_nb(codes):  # pragma: no cover - compiled
    # per row of codes (R, T): the smallest rotation of all T codes (what cyclic_key holds)
    # and of the first p codes, p the minimal period (what cycle_key holds), and p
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


@numba.njit(cache=True)
def _std_traces_nb(beh, lengths, cos_d, sin_d):  # pragma: no cover - compiled
    # per row of beh (R, P - 1, n): its trace (as _trace_nb) centred and scaled to unit norm
    # (as _standardise), and whether it is a still arm
    R, T, n = beh.shape
    std = np.zeros((R, T + 1, 2))
    still = np.zeros(R, dtype=np.bool_)
    for r in range(R):
        tr = _trace_nb(lengths[r], beh[r], cos_d, sin_d)
        mx = tr[:, 0].mean()
        my = tr[:, 1].mean()
        norm = 0.0
        for t in range(T + 1):
            norm += (tr[t, 0] - mx) ** 2 + (tr[t, 1] - my) ** 2
        norm = np.sqrt(norm)
        if norm <= 1e-9 * max(1.0, np.abs(tr).max()):
            still[r] = True
            continue
        for t in range(T + 1):
            std[r, t, 0] = (tr[t, 0] - mx) / norm
            std[r, t, 1] = (tr[t, 1] - my) / norm
    return std, still


@numba.njit(cache=True, inline="always")
def _fit_nb(std, i, j):  # pragma: no cover - compiled
    # (s_1 + s_2)^2 of M = A_i^T A_j: one minus the disparity of the pair (procrustes_disparity_2d)
    m00 = m01 = m10 = m11 = 0.0
    for t in range(std.shape[1]):
        m00 += std[i, t, 0] * std[j, t, 0]
        m01 += std[i, t, 0] * std[j, t, 1]
        m10 += std[i, t, 1] * std[j, t, 0]
        m11 += std[i, t, 1] * std[j, t, 1]
    return m00 * m00 + m01 * m01 + m10 * m10 + m11 * m11 + 2.0 * abs(m00 * m11 - m01 * m10)


@numba.njit(cache=True, inline="always")
def _find_nb(parent, i):  # pragma: no cover - compiled
    while parent[i] != i:
        parent[i] = parent[parent[i]]
        i = parent[i]
    return i


@numba.njit(cache=True)
def _kd_tree_nb(X):  # pragma: no cover - compiled
    # A k-d tree of the rows of X: node v holds perm[lo[v]:hi[v]] inside the box
    # lower[v]..upper[v]; an inner node has the children left[v] and left[v] + 1, the halves
    # of its rows along its box's widest side.
    N, D = X.shape
    perm = np.arange(N)
    size = 2 * N + 1
    lo = np.zeros(size, dtype=np.int64)
    hi = np.zeros(size, dtype=np.int64)
    left = np.full(size, -1, dtype=np.int64)
    lower = np.empty((size, D))
    upper = np.empty((size, D))
    hi[0] = N
    nodes = 1
    todo = [0]
    while todo:
        v = todo.pop()
        a, b = lo[v], hi[v]
        for d in range(D):
            lower[v, d], upper[v, d] = np.inf, -np.inf
            for x in range(a, b):
                lower[v, d] = min(lower[v, d], X[perm[x], d])
                upper[v, d] = max(upper[v, d], X[perm[x], d])
        side = np.argmax(upper[v] - lower[v])
        if b - a <= _LEAF or upper[v, side] <= lower[v, side]:
            continue
        part = perm[a:b]
        perm[a:b] = part[np.argsort(X[part, side])]
        left[v] = nodes
        lo[nodes], hi[nodes], lo[nodes + 1], hi[nodes + 1] = a, (a + b) // 2, (a + b) // 2, b
        todo.append(nodes)
        todo.append(nodes + 1)
        nodes += 2
    return perm, lo[:nodes], hi[:nodes], left[:nodes], lower[:nodes], upper[:nodes]


@numba.njit(cache=True, fastmath=True)
def _box_distance_nb(lower, upper, q):  # pragma: no cover - compiled
    # The squared distance from q to the box lower..upper (as _leaf_distances_nb: SIMD).
    far = 0.0
    for d in range(q.shape[0]):
        e = max(lower[d] - q[d], q[d] - upper[d], 0.0)
        far += e * e
    return far


@numba.njit(cache=True, fastmath=True)
def _leaf_distances_nb(X, lo, hi, q, out):  # pragma: no cover - compiled
    # out[x - lo]: the squared distance from q to X[x], for the rows lo <= x < hi of a leaf.
    # Summed in any order (fastmath: SIMD, about half the join's time saved over an early
    # exit per row): the distances only choose which pairs are tested, with the radius's
    # slack far above the rounding, so the classes do not change.
    for x in range(lo, hi):
        far = 0.0
        for d in range(X.shape[1]):
            e = X[x, d] - q[d]
            far += e * e
        out[x - lo] = far


@numba.njit(cache=True)
def _kd_join_nb(std, parent, queries, rows_q, X, rows_x, threshold, radius):  # pragma: no cover
    # Unites row rows_q[a] with every row rows_x[x] whose disparity is below threshold. A
    # pair is tested only when its features (queries[a], X[x]) are within radius, and not
    # when its rows are one class already; a node of the k-d tree of X whose rows are all of
    # the query's class is skipped whole.
    perm, lo, hi, left, lower, upper = _kd_tree_nb(X)
    X, rows_x = X[perm], rows_x[perm]  # in leaf order: a leaf's rows are read in a row
    r2 = radius * radius
    whole = np.zeros(lo.size, dtype=np.bool_)  # all the node's rows one class
    todo = np.empty(2 * lo.size, dtype=np.int64)
    far_x = np.empty((hi - lo).max())  # squared distances from q to a leaf's rows
    for a in range(queries.shape[0]):
        i, q = rows_q[a], queries[a]
        todo[0] = 0
        top = 1
        while top:
            top -= 1
            v = todo[top]
            if _box_distance_nb(lower[v], upper[v], q) > r2:
                continue
            if whole[v] and _find_nb(parent, rows_x[lo[v]]) == _find_nb(parent, i):
                continue
            if left[v] >= 0:
                u = left[v]
                whole[v] = (
                    whole[u]
                    and whole[u + 1]
                    and _find_nb(parent, rows_x[lo[u]]) == _find_nb(parent, rows_x[lo[u + 1]])
                )
                todo[top], todo[top + 1] = u, u + 1
                top += 2
                continue
            _leaf_distances_nb(X, lo[v], hi[v], q, far_x)
            for x in range(lo[v], hi[v]):
                if far_x[x - lo[v]] > r2:
                    continue
                j = rows_x[x]
                c, e = _find_nb(parent, i), _find_nb(parent, j)
                if c != e and 1.0 - _fit_nb(std, i, j) < threshold:
                    parent[max(c, e)] = min(c, e)
            first = _find_nb(parent, rows_x[lo[v]])
            whole[v] = True
            for x in range(lo[v], hi[v]):
                if _find_nb(parent, rows_x[x]) != first:
                    whole[v] = False
                    break


#: Rows of a leaf of :func:`_kd_tree_nb` at most.
_LEAF = 48


def _pivot_fits(std: np.ndarray, rows: np.ndarray, pivots: np.ndarray) -> tuple:
    """``|<p, z>|^2`` and ``|<p, conj z>|^2`` of the rows' traces ``z`` and the pivots ``p``.

    A unit trace of ``P`` points read as a complex vector ``z`` has the projector
    ``z z^H``; the Frobenius inner product of two projectors is ``|<z_i, z_j>|^2``, the best
    fit of the two over rotations (over mirrorings: ``conj z_j``).
    """
    x, y = std[rows, :, 0], std[rows, :, 1]
    px, py = pivots[:, :, 0].T, pivots[:, :, 1].T
    xa, xb, ya, yb = x @ px, x @ py, y @ px, y @ py
    return (xa + yb) ** 2 + (ya - xb) ** 2, (xa - yb) ** 2 + (ya + xb) ** 2


def _shape_features(std: np.ndarray, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Features of the rows' traces and of their mirror images, at most a trace distance apart.

    Two unit traces fit (:func:`_fit_nb`, over rotations) with ``f`` iff their projectors
    ``z z^H`` are ``sqrt(2 - 2 f)`` apart. The features are the projectors' coordinates on
    orthonormal directions (the principal directions of a sample, in the span of
    :data:`_PIVOTS` rows' projectors), so two rows' features are never farther apart than
    their projectors: pairs whose features are farther than the threshold's distance cannot
    fit well enough, whatever the directions.
    """
    m = rows.size
    pivots = std[rows[np.linspace(0, m - 1, min(_PIVOTS, m)).astype(np.int64)]]
    gram = _pivot_fits(pivots, np.arange(len(pivots)), pivots)[0]
    w, v = np.linalg.eigh(gram)
    keep = w > 1e-6 * w.max()  # independent directions, well conditioned
    basis = v[:, keep] / np.sqrt(w[keep])  # projectors' coordinates = fits @ basis
    sample = _pivot_fits(std, rows[:: max(1, m // _KEY_CHUNK)], pivots)[0] @ basis
    sample -= sample.mean(axis=0)
    _, axes = np.linalg.eigh(sample.T @ sample)  # principal directions, the widest last
    basis = basis @ axes[:, ::-1][:, :_DIMS]
    f, mirrored = np.empty((m, basis.shape[1])), np.empty((m, basis.shape[1]))
    for lo in range(0, m, _KEY_CHUNK):
        fits, fits_mirrored = _pivot_fits(std, rows[lo : lo + _KEY_CHUNK], pivots)
        f[lo : lo + _KEY_CHUNK] = fits @ basis
        mirrored[lo : lo + _KEY_CHUNK] = fits_mirrored @ basis
    return f, mirrored


#: Pivot traces and feature dimensions of :func:`_shape_features`.
_PIVOTS, _DIMS = 64, 16


def _link_shapes(std, still, joints, parent, threshold: float) -> None:
    """Unites two rows of different joint counts whose disparity is below ``threshold``.

    The union-find forest ``parent`` is changed in place.
    Still arms have disparity 0 among themselves and 1 to any drawing. The moving rows are
    compared through :func:`_shape_features`: each joint count's rows against a k-d tree of
    another's (their traces and mirror images), so the cost grows with the pairs of similar
    shapes rather than with all pairs.
    """
    n = len(std)
    if threshold <= 0.0:
        return
    if threshold > 1.0:  # every pair of different joint counts is linked (still arms too)
        unite_nb(parent, np.stack([np.zeros(n, dtype=np.int64), np.arange(n)], axis=1))
        return
    # of two joint counts or more, every still arm is linked to every other: one class
    stills = np.nonzero(still)[0]
    if stills.size and (joints[stills] != joints[stills[0]]).any():
        unite_nb(parent, np.stack([np.full(stills.size, stills[0]), stills], axis=1))
    moving = np.nonzero(~still)[0]
    counts = np.unique(joints[moving])
    if counts.size < 2:
        return
    f, mirrored = _shape_features(std, moving)
    radius = np.sqrt(2.0 * threshold) * (1.0 + 1e-6) + 1e-9  # float slack: a superset
    for ca, a in enumerate(counts):
        mine = np.nonzero(joints[moving] == a)[0]
        # queried in the order of their own k-d tree: one query's neighbours are the next
        # one's, so the nodes and classes it reads are still in the cache
        mine = mine[_kd_tree_nb(f[mine])[0]]
        for b in counts[ca + 1 :]:
            theirs = np.nonzero(joints[moving] == b)[0]
            _kd_join_nb(
                std,
                parent,
                f[mine],
                moving[mine],
                np.concatenate([f[theirs], mirrored[theirs]]),
                np.concatenate([moving[theirs], moving[theirs]]),
                float(threshold),
                radius,
            )


@numba.njit(cache=True)
def roots_nb(parent):  # pragma: no cover - compiled
    return np.array([_find_nb(parent, i) for i in range(parent.size)], dtype=np.int64)


@numba.njit(cache=True)
def unite_nb(parent, pairs):  # pragma: no cover - compiled
    for r in range(pairs.shape[0]):
        a, b = _find_nb(parent, pairs[r, 0]), _find_nb(parent, pairs[r, 1])
        if a != b:
            parent[max(a, b)] = min(a, b)


#: Behaviours of one shape whose cyclic keys :func:`behaviour_classes` computes at once.
_KEY_CHUNK = 8192


def _code_bytes(codes: np.ndarray, lengths: np.ndarray) -> list[bytes]:
    """The bytes of each row's first ``lengths[r]`` codes, equal iff the codes are equal.

    A row whose codes fit a byte (every row of arms up to five joints: the codes are below
    3^5) is held as uint8, an eighth of its int64 bytes; the others as int64. A first byte
    tells the two kinds apart, so they never meet.
    """
    inside = np.arange(codes.shape[1])[None, :] < lengths[:, None]
    lo = np.where(inside, codes, 0).min(axis=1, initial=0)
    hi = np.where(inside, codes, 0).max(axis=1, initial=0)
    fits = ((lo >= 0) & (hi < 256)).tolist()
    narrow = codes.astype(np.uint8)
    return [
        b"\x01" + narrow[r, :k].tobytes() if ok else b"\x08" + codes[r, :k].tobytes()
        for r, (k, ok) in enumerate(zip(lengths.tolist(), fits, strict=True))
    ]


def _exact_key(actions) -> tuple:
    """A key equal for two action arrays iff they are equal (shape and values).

    The values are compared as int64 (as integers); those that fit 16 bits (every recorded
    behaviour: actions are at most 180 degrees) are keyed by their int16 bytes, a quarter of
    the int64 ones, the others by their int64 bytes under another tag (the kinds never meet:
    whether the values fit is part of what is equal).
    """
    if isinstance(actions, np.ndarray) and actions.dtype == np.int16 and actions.size:
        return actions.shape, 16, actions.tobytes()  # what a model keeps: no conversions
    a = np.ascontiguousarray(actions, dtype=np.int64)
    if a.size and -(2**15) <= a.min() and a.max() < 2**15:
        return a.shape, 16, a.astype(np.int16).tobytes()
    return a.shape, 64, a.tobytes()


def behaviour_classes(
    behaviours: Sequence[tuple[Sequence[float], np.ndarray]],
    threshold: float = TRADITION_THRESHOLD,
    step: int = 10,
) -> np.ndarray:
    """Class label of each ``(lengths, actions)`` behaviour: the traditions they form.

    Two behaviours are *the same* when their actions agree up to a cyclic shift (equal joint
    counts; also when both repeat the same cycle seen at different phases, :func:`cycle_key`)
    or the Procrustes disparity of their traces is below ``threshold`` (different joint
    counts); classes are the connected components of that relation (its transitive closure),
    so the labels do not depend on the agents' order. Labels are ``0, 1, ...`` in
    order of first appearance. Cross-joint-count comparisons use one representative trace per
    cyclic class (its first member, on its own arm).

    The keys and traces are compiled, and two traces are compared only when a few of their
    rotation-free coordinates (:func:`_shape_features`) do not already prove them far apart,
    and only while they are in different classes: the cost grows with the pairs of similar
    shapes rather than with all pairs.

    Examples:
        >>> a, b = np.array([[10, 0, 0], [0, 10, 0]] * 2), np.array([[0, 0, 10]] * 4)
        >>> behaviour_classes([((20, 20, 20), a), ((20, 20, 20), np.roll(a, 1, axis=0)),
        ...                    ((20, 20, 20), b)]).tolist()
        [0, 0, 1]
        >>> behaviour_classes([((20, 20, 20), np.array([[10, 0, 0]] * 8)),
        ...                    ((10,) * 5, np.array([[10, 0, 0, 0, 0]] * 8))]).tolist()
        [0, 0]
    """
    n = len(behaviours)
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    # identical action arrays first (a converged population has few), then cyclic classes
    exact: dict = {}
    exact_of = np.empty(n, dtype=np.int64)
    for i, (_, acts) in enumerate(behaviours):
        exact_of[i] = exact.setdefault(_exact_key(acts), len(exact))
    del exact  # (its keys: a copy of every distinct behaviour)
    firsts = np.unique(exact_of, return_index=True)[1].tolist()
    # cyclic_key's and cycle_key's keys (as bytes), for all behaviours of one shape at once
    shapes = [np.shape(behaviours[i][1]) for i in firsts]
    joints = [s[1] if len(s) == 2 else 0 for s in shapes]
    whole: list[bytes] = [b""] * len(firsts)
    cycle: list[bytes | None] = [None] * len(firsts)
    for shape in set(shapes):
        if len(shape) != 2 or 0 in shape:
            continue  # no ticks: the empty key, no cycle
        rows = [e for e, s in enumerate(shapes) if s == shape]
        for lo in range(0, len(rows), _KEY_CHUNK):  # a chunk at a time: bounded int64 copies
            part = rows[lo : lo + _KEY_CHUNK]
            acts = np.stack([np.asarray(behaviours[firsts[e]][1], dtype=np.int64) for e in part])
            w, period, c = _rotation_keys_nb(np.ascontiguousarray(action_codes(acts, step)))
            w_keys = _code_bytes(w, np.full(len(part), shape[0]))
            c_keys = _code_bytes(c, period)
            for r, e in enumerate(part):
                whole[e] = w_keys[r]
                if 2 * period[r] <= shape[0]:
                    cycle[e] = c_keys[r]
    keys: dict = {}
    cycles: dict = {}
    group_of_exact = np.empty(len(firsts), dtype=np.int64)
    reps: list[int] = []
    links: list[tuple[int, int]] = []
    for e, i in enumerate(firsts):
        g = keys.setdefault((joints[e], whole[e]), len(reps))
        if g == len(reps):
            reps.append(i)
        group_of_exact[e] = g
        if cycle[e] is not None:
            h = cycles.setdefault((joints[e], cycle[e]), g)
            if h != g:
                links.append((h, g))
    group = group_of_exact[exact_of]
    parent = np.arange(len(reps), dtype=np.int64)
    unite_nb(parent, np.array(links, dtype=np.int64).reshape(-1, 2))
    rep_joints = np.array([np.shape(behaviours[r][1])[1] for r in reps], dtype=np.int64)
    if len(set(rep_joints.tolist())) > 1:
        P = min(len(behaviours[r][1]) for r in reps) + 1
        std = np.zeros((len(reps), P, 2))
        still = np.zeros(len(reps), dtype=bool)
        cos_d, sin_d = cos_sin_by_degree(int(step))
        for nj in set(rep_joints.tolist()):
            every = np.nonzero(rep_joints == nj)[0]
            for lo in range(0, every.size, _KEY_CHUNK):  # bounded int64 copies, as above
                rows = every[lo : lo + _KEY_CHUNK]
                acts = np.stack([np.asarray(behaviours[reps[r]][1])[: P - 1] for r in rows])
                lengths = np.array([behaviours[reps[r]][0] for r in rows], dtype=float)
                std[rows], still[rows] = _std_traces_nb(
                    acts.astype(np.int64), lengths, cos_d, sin_d
                )
        _link_shapes(std, still, rep_joints, parent, float(threshold))
    root = roots_nb(parent)[group]
    _, first = np.unique(root, return_index=True)
    order = np.empty(len(reps), dtype=np.int64)
    order[root[np.sort(first)]] = np.arange(first.size)
    return order[root]


def _shares(labels: Iterable[int]) -> np.ndarray:
    counts = np.bincount(np.asarray(list(labels), dtype=np.int64))
    counts = counts[counts > 0]
    return counts / counts.sum()


def diversity_shannon(labels: Iterable[int]) -> float | None:
    """Shannon index ``-sum_k p_k ln p_k`` of class shares (0 when everyone is alike).

    Examples:
        >>> diversity_shannon([0, 0, 0]), round(diversity_shannon([0, 1, 2, 3]), 4)
        (0.0, 1.3863)
    """
    p = _shares(labels)
    return None if p.size == 0 else _clean(-(p * np.log(p)).sum())


def diversity_simpson(labels: Iterable[int]) -> float | None:
    """Gini-Simpson index ``1 - sum_k p_k^2``: the chance two random agents differ.

    Examples:
        >>> diversity_simpson([0, 0, 0]), diversity_simpson([0, 0, 1, 1])
        (0.0, 0.5)
    """
    p = _shares(labels)
    return None if p.size == 0 else _clean(1.0 - (p * p).sum())


def consensus(labels: Iterable[int]) -> float | None:
    """Share of agents in the largest class.

    Examples:
        >>> consensus([0, 0, 1, 2])
        0.5
    """
    p = _shares(labels)
    return None if p.size == 0 else _clean(p.max())


def emergence(
    behaviours: Sequence[tuple[Sequence[float], np.ndarray]],
    threshold: float = TRADITION_THRESHOLD,
    step: int = 10,
) -> dict:
    """``traditions``, ``diversity_shannon``, ``diversity_simpson``, ``consensus`` of a run.

    Args:
        behaviours: The agents' last-exposure behaviours, ``[(lengths, actions), ...]``.
        threshold: See :func:`behaviour_classes`.
        step: Joint angle step in degrees.

    Returns:
        The four columns; all ``None`` when there are no behaviours.

    Examples:
        >>> a = np.array([[10, 0, 0]] * 6)
        >>> emergence([((20, 20, 20), a)] * 3)
        {'traditions': 1, 'diversity_shannon': 0.0, 'diversity_simpson': 0.0, 'consensus': 1.0}
    """
    if not behaviours:
        return dict.fromkeys(EMERGENCE_COLUMNS)
    labels = behaviour_classes(behaviours, threshold, step)
    return {
        "traditions": int(labels.max()) + 1,
        "diversity_shannon": diversity_shannon(labels),
        "diversity_simpson": diversity_simpson(labels),
        "consensus": consensus(labels),
    }


def diversity_over_runs(
    runs: Sequence[Sequence[tuple[Sequence[float], np.ndarray]]],
    threshold: float = TRADITION_THRESHOLD,
    step: int = 10,
) -> dict:
    """How many different proto-cultures the replicates of one setting produce.

    Each run contributes its *emergent behaviour*: a member of its largest class (the first
    agent in it). These are classed with :func:`behaviour_classes` and summarised over runs.

    Args:
        runs: Per run, the agents' last-exposure behaviours ``[(lengths, actions), ...]``
            (runs without behaviours are skipped).
        threshold: See :func:`behaviour_classes`.
        step: Joint angle step in degrees.

    Returns:
        ``runs`` (counted), ``behaviours`` (distinct emergent behaviours),
        ``diversity_shannon``, ``diversity_simpson`` and ``consensus`` (share of runs sharing the
        most common emergent behaviour); ``None`` values when no run counts.

    Examples:
        >>> one, two = np.array([[10, 0]] * 4), np.array([[0, -10]] * 4)
        >>> d = diversity_over_runs([[((20, 20), one)] * 3, [((20, 20), two)], [((20, 20), one)]])
        >>> d["runs"], d["behaviours"], round(d["diversity_simpson"], 4), round(d["consensus"], 4)
        (3, 2, 0.4444, 0.6667)
    """
    emergent = []
    for run in runs:
        if not run:
            continue
        labels = behaviour_classes(run, threshold, step)
        biggest = int(np.argmax(np.bincount(labels)))
        emergent.append(run[int(np.argmax(labels == biggest))])
    if not emergent:
        return {
            "runs": 0,
            "behaviours": None,
            "diversity_shannon": None,
            "diversity_simpson": None,
            "consensus": None,
        }
    labels = behaviour_classes(emergent, threshold, step)
    return {
        "runs": len(emergent),
        "behaviours": int(labels.max()) + 1,
        "diversity_shannon": diversity_shannon(labels),
        "diversity_simpson": diversity_simpson(labels),
        "consensus": consensus(labels),
    }


def tradition_survival(
    exposures: Sequence[int], carried: Sequence[bool], oldest_birth: Sequence[int]
) -> int | None:
    """Complete replacements of the population the final majority tradition has outlived.

    The tradition's tenure starts at the earliest exposure from which, up to the last, at
    least one imitator performs it in every exposure (``carried``). Counting from there, a
    *complete replacement* is reached at the first exposure at which every imitator arrived
    after the previous mark (the tenure's start, then each replacement reached).

    Args:
        exposures: The exposures, in order.
        carried: Per exposure, whether some imitator performs the final majority tradition.
        oldest_birth: The earliest arrival (``birth``) among the imitators in each exposure.

    Returns:
        The number of complete replacements (``None`` without exposures).

    Examples:
        >>> # carried from exposure 2 on; everybody is new by 3, and again by 5
        >>> tradition_survival(range(6), [True, False] + [True] * 4, [0, 0, 0, 3, 3, 5])
        2
    """
    exposures, carried = list(exposures), list(carried)
    if not exposures:
        return None
    k = len(exposures) - 1
    while k > 0 and carried[k - 1]:
        k -= 1
    mark, count = exposures[k], 0
    for exposure, oldest in zip(exposures[k:], list(oldest_birth)[k:], strict=True):
        if oldest > mark:
            count += 1
            mark = exposure
    return count
