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
from scipy.spatial import procrustes

from .rabit.correspondence import corresponding_joints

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


def _disparity_many(a: np.ndarray, b: np.ndarray) -> np.ndarray:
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
@numba.njit(cache=True)
def _trace_nb(lengths, actions, cos_t, sin_t, step):  # pragma: no cover - compiled
    T, n = actions.shape
    out = np.empty((T + 1, 2))
    state = np.zeros(n, dtype=np.int64)
    for t in range(T + 1):
        if t > 0:
            for j in range(n):
                state[j] += actions[t - 1, j]
        ang = 0
        x = 0.0
        y = 0.0
        for j in range(n):
            ang += state[j]
            k = (ang % 360) // step
            x += lengths[j] * cos_t[k]
            y += lengths[j] * sin_t[k]
        out[t, 0] = x
        out[t, 1] = y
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
    m, n = a.shape[0], b.shape[0]
    prev = np.arange(n + 1)
    cur = np.empty(n + 1, dtype=np.int64)
    for i in range(1, m + 1):
        cur[0] = i
        x = a[i - 1]
        for j in range(1, n + 1):
            c = prev[j - 1] + (0 if x == b[j - 1] else 1)
            c = min(c, prev[j] + 1)
            cur[j] = min(c, cur[j - 1] + 1)
        prev, cur = cur, prev
    return prev[n]


def _fast_trace(lengths, actions, step) -> np.ndarray:
    c, s = _cos_sin(int(step))
    return _trace_nb(
        np.asarray(lengths, dtype=float),
        np.ascontiguousarray(actions, dtype=np.int64),
        c,
        s,
        int(step),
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
    out = dict.fromkeys(FIDELITY_COLUMNS)
    behaviour = np.asarray(behaviour, dtype=np.int64)
    own = _fast_trace(lengths, behaviour, step)

    def compare(suffix: str, other: np.ndarray, other_trace: np.ndarray) -> None:
        dist, disp = _pair_nb(own, other_trace)
        out[f"trace_distance_{suffix}"] = _clean(dist)
        out[f"shape_disparity_{suffix}"] = _clean(disp)
        out[f"action_identity_{suffix}"] = action_identity(behaviour, other)

    if model_behaviour is not None:
        model_behaviour = np.asarray(model_behaviour, dtype=np.int64)
        compare("to_model", model_behaviour, _fast_trace(model_lengths, model_behaviour, step))
    if origin_behaviour is not None:
        origin_behaviour = np.asarray(origin_behaviour, dtype=np.int64)
        compare(
            "to_origin", origin_behaviour, _origin_trace(origin_lengths, origin_behaviour, step)
        )
        out["action_edit_distance_to_origin"] = _edit_distance_fast(
            behaviour, origin_behaviour, step
        )
    return out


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
        if len(codes) == 0:
            return
        if self._t_next is not None and t0 != self._t_next:
            raise ValueError(f"blocks must be consecutive: expected tick {self._t_next}, got {t0}")
        if self._t_first is None:
            self._t_first = t0
        B, h = len(codes), len(self._hist)
        x = np.concatenate([self._hist, codes])  # ticks t0 - h .. t0 + B - 1
        ticks = t0 + np.arange(B)
        lowest = np.iinfo(np.int64).min
        since = None  # (B, n): best period per agent
        for p in range(1, self.P + 1):
            # x(t) == x(t - p) needs tick t - p to exist: rows v0.. of the block
            v0 = min(max(0, p - h), B)
            ok = np.zeros((B, self.n), dtype=bool)
            ok[v0:] = x[h + v0 :] == x[h + v0 - p : h + B - p]
            # where the relation breaks at t, a p-periodic stretch can start at t - p + 1
            # (never before the first tick seen)
            brk = np.empty((B + 1, self.n), dtype=np.int64)
            brk[0] = self._since[p - 1]
            brk[1:] = np.where(ok, lowest, np.maximum(ticks - p + 1, self._t_first)[:, None])
            np.maximum.accumulate(brk, axis=0, out=brk)
            self._since[p - 1] = brk[-1]
            since = brk[1:] if since is None else np.minimum(since, brk[1:])
        length = ticks[:, None] - since + 1
        for w, found in self.ticks.items():
            if found is not None:
                continue
            done = np.all(length >= w, axis=1)
            if done.any():
                self.ticks[w] = int(since[int(np.argmax(done))].max())
        self.converged_tick = self.ticks[self.window]
        self._hist = x[-self.P :]
        self._t_next = t0 + B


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
        return int(_period_linear(np.ascontiguousarray(c, dtype=np.int64)))
    idx = np.arange(T)
    rot = c[(idx[:, None] + idx[None, :]) % T]  # rot[p, t] = c[(t + p) % T]
    ok = ((rot == c[None, :]) | (idx[None, :] >= T - idx[:, None])).all(axis=1)
    ok[0] = False
    return int(np.argmax(ok)) if ok.any() else T


@numba.njit(cache=True)
def _period_linear(c):  # pragma: no cover - compiled
    """:func:`minimal_period` of int64 codes in O(T): ``T`` minus the longest proper border.

    The border comes from the KMP prefix function; :mod:`culture_sim.traditions` calls this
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


class _UnionFind:
    def __init__(self, n: int):
        self.parent = list(range(n))

    def find(self, i: int) -> int:
        while self.parent[i] != i:
            self.parent[i] = self.parent[self.parent[i]]
            i = self.parent[i]
        return i

    def union(self, i: int, j: int) -> None:
        ri, rj = self.find(i), self.find(j)
        if ri != rj:
            self.parent[max(ri, rj)] = min(ri, rj)


def behaviour_classes(
    behaviours: Sequence[tuple[Sequence[float], np.ndarray]],
    threshold: float = TRADITION_THRESHOLD,
    step: int = 10,
    chunk: int = 512,
) -> np.ndarray:
    """Class label of each ``(lengths, actions)`` behaviour: the traditions they form.

    Two behaviours are *the same* when their actions agree up to a cyclic shift (equal joint
    counts; also when both repeat the same cycle seen at different phases, :func:`cycle_key`)
    or the Procrustes disparity of their traces is below ``threshold`` (different joint
    counts); classes are the connected components of that relation (its transitive closure),
    so the labels do not depend on the agents' order. Labels are ``0, 1, ...`` in
    order of first appearance. Cross-joint-count comparisons use one representative trace per
    cyclic class (its first member, on its own arm).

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
        a = np.ascontiguousarray(acts, dtype=np.int64)
        k = (a.shape, a.tobytes())
        exact_of[i] = exact.setdefault(k, len(exact))
    firsts = np.unique(exact_of, return_index=True)[1]
    keys: dict = {}
    cycles: dict = {}
    group_of_exact = np.empty(len(exact), dtype=np.int64)
    reps: list[int] = []
    links: list[tuple[int, int]] = []
    for e, i in enumerate(firsts):
        acts = behaviours[int(i)][1]
        k = cyclic_key(acts, step)
        if k not in keys:
            keys[k] = len(reps)
            reps.append(int(i))
        g = keys[k]
        group_of_exact[e] = g
        ck = cycle_key(acts, step)
        if ck is not None:
            if ck in cycles:
                links.append((cycles[ck], g))
            else:
                cycles[ck] = g
    group = group_of_exact[exact_of]
    uf = _UnionFind(len(reps))
    for gi, gj in links:
        uf.union(gi, gj)
    joints = np.array([np.asarray(behaviours[r][1]).shape[1] for r in reps])
    if len(set(joints.tolist())) > 1:
        P = min(len(behaviours[r][1]) for r in reps) + 1
        std = []
        still = []
        for r in reps:
            lengths, acts = behaviours[r]
            s = _standardise(trace(lengths, acts, step)[:P])
            still.append(s is None)
            std.append(np.zeros((P, 2)) if s is None else s)
        std, still = np.array(std), np.array(still)
        counts = sorted(set(joints.tolist()))
        for ka, na in enumerate(counts):  # only pairs of different joint counts
            ia = np.nonzero(joints == na)[0]
            ib = np.nonzero(np.isin(joints, counts[ka + 1 :]))[0]
            if ib.size == 0:
                continue
            for lo in range(0, ia.size, chunk):
                rows = ia[lo : lo + chunk]
                d = _disparity_many(std[rows], std[ib])
                sa, sb = still[rows][:, None], still[ib][None, :]
                d = np.where(sa & sb, 0.0, np.where(sa | sb, 1.0, d))
                for gi, gj in zip(*np.nonzero(d < threshold), strict=True):
                    uf.union(int(rows[gi]), int(ib[gj]))
    root = np.array([uf.find(g) for g in range(len(reps))])
    _, first = np.unique(root[group], return_index=True)
    order = {int(root[group][f]): k for k, f in enumerate(sorted(first))}
    return np.array([order[int(r)] for r in root[group]], dtype=np.int64)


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
