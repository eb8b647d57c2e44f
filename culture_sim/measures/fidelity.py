"""The fidelity columns of ``exposures.csv`` (docs/measures.md), compiled.

Per agent and exposure, the ``*_to_model`` / ``*_to_origin`` columns: trace distance, shape
disparity and action identity to the model and to the origin, and the action edit distance to
the origin (:mod:`~culture_sim.measures.metrics` defines each). :func:`fidelity_arrays`
computes them for many agent x exposure rows at once (the model calls it once per batch of
closed windows), :func:`fidelity_columns` gives them as lists of values and ``None``;
:func:`fidelity` is the same for one row. The compiled comparisons follow the
numpy definitions rule by rule (:func:`levenshtein_nb` is
:func:`~culture_sim.measures.metrics.levenshtein` over 64-bit words), and the tests check
them against those definitions.
"""

from __future__ import annotations

from collections.abc import Sequence

import numba
import numpy as np

from ..rabit.correspondence import corresponding_joints
from .metrics import cos_sin_by_degree, traces_nb

__all__ = ["FIDELITY_COLUMNS", "levenshtein_nb", "fidelity_arrays", "fidelity_columns", "fidelity"]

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
def _pattern_masks_nb(a, words):  # pragma: no cover - compiled
    # (distinct, peq): the distinct elements of a, sorted, and peq[s, w], where the s-th
    # of them stands in a, as the bits of `words` 64-bit words
    m = a.shape[0]
    one = np.uint64(1)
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
    peq = np.zeros((k + 1, words), dtype=np.uint64)
    for i in range(m):
        peq[sym[i], i // 64] |= one << np.uint64(i % 64)
    return distinct[: k + 1], peq


@numba.njit(cache=True)
def levenshtein_nb(a, b):  # pragma: no cover - compiled
    """:func:`~culture_sim.measures.metrics.levenshtein` of two int64 code arrays, compiled.

    The same bit-parallel columns, the bit vectors of ``len(a)`` bits held in 64-bit words;
    the addition's carry and the shifted-out bits pass from each word to the next (bits
    beyond ``len(a)`` in the last word take any values: nothing flows down from them).
    """
    if a.shape[0] > b.shape[0]:  # the shorter one as the bit vectors: fewer words
        a, b = b, a
    m, n = a.shape[0], b.shape[0]
    if m == 0:  # (n == 0 too: m <= n)
        return n
    words = (m + 63) // 64
    one, zero = np.uint64(1), np.uint64(0)
    distinct, peq = _pattern_masks_nb(a, words)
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


@numba.njit(cache=True)
def _edit_nb(aa, ab, ia, ib, step):  # pragma: no cover - compiled
    # action_edit_distance's Levenshtein distance (not yet divided by the longer length) of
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
    return levenshtein_nb(ca, cb)


@numba.njit(cache=True)
def _compare_nb(rows, refs, which, corr, step, edit):  # pragma: no cover - compiled
    # per row a with which[a] >= 0, against reference r = which[a] (fidelity's compare):
    # trace distance, shape disparity, action identity (nan across joint counts), edit
    # distance count (corr[n, rn]: the corresponding joints' indices of n and rn joints);
    # rows: (actions, joints, traces), refs: (actions, joints, traces, ticks), each trace
    # (traces_nb) made once for all the comparisons it enters
    beh, nj, traces = rows
    ref, ref_nj, ref_traces, ref_T = refs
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


def _clean(x: np.ndarray) -> np.ndarray:
    """Values as :func:`clean_float` leaves them (nan stays nan)."""
    return np.where(np.abs(x) < 1e-15, 0.0, x)


def fidelity_columns(*args, **kwargs) -> dict[str, list]:
    """:func:`fidelity` of many agent x exposure rows at once, column by column.

    The arguments of :func:`fidelity_arrays`; returns ``{column: [value per row]}`` for
    :data:`FIDELITY_COLUMNS` as :func:`fidelity` gives them (``None`` where a measure does
    not apply).
    """
    arrays = fidelity_arrays(*args, **kwargs)
    return {c: [None if v != v else v for v in x.tolist()] for c, x in arrays.items()}


def fidelity_arrays(
    behaviours: np.ndarray,
    n_joints: np.ndarray,
    lengths: np.ndarray,
    models: np.ndarray,
    model_joints: np.ndarray,
    model_lengths: np.ndarray,
    origin_of: np.ndarray,
    origins: Sequence[tuple[Sequence[float], np.ndarray]],
    step: int = 10,
) -> dict[str, np.ndarray]:
    """:func:`fidelity` of many agent x exposure rows at once, each column a float array.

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
        ``{column: (A,) floats}`` for :data:`FIDELITY_COLUMNS`, as :func:`fidelity` gives
        them, ``nan`` where :func:`fidelity` gives ``None``.
    """
    beh = np.ascontiguousarray(behaviours, dtype=np.int64)
    A, T = beh.shape[:2]
    nj = np.asarray(n_joints, dtype=np.int64)
    cos_sin = cos_sin_by_degree(int(step))
    traces = traces_nb(
        np.ascontiguousarray(lengths, dtype=float), beh, nj, np.full(A, T, np.int64), *cos_sin
    )
    mine = beh, nj, traces
    out = _to_model(mine, models, model_joints, model_lengths, cos_sin, int(step))
    out |= _to_origin(mine, origin_of, origins, cos_sin, int(step))
    return {c: out[c] for c in FIDELITY_COLUMNS}


_COMPARED = ("trace_distance", "shape_disparity", "action_identity")


def _to_model(mine: tuple, models, model_joints, model_lengths, cos_sin, step: int) -> dict:
    """The ``*_to_model`` columns of :func:`fidelity_arrays`: row ``a`` against ``models[a]``."""
    A = mine[0].shape[0]
    mj = np.asarray(model_joints, dtype=np.int64)
    seen = np.ascontiguousarray(models, dtype=np.int64)
    ml = np.ascontiguousarray(model_lengths, dtype=float)
    seen_T = np.full(A, seen.shape[1], dtype=np.int64)
    which = np.where(mj > 0, np.arange(A), -1)
    got = _compare(mine, (seen, mj, ml, seen_T), which, cos_sin, step, False)
    return {f"{col}_to_model": _clean(got[:, c]) for c, col in enumerate(_COMPARED)}


def _to_origin(mine: tuple, origin_of, origins, cos_sin, step: int) -> dict:
    """The ``*_to_origin`` columns of :func:`fidelity_arrays`: row ``a`` against its origin.

    The origins are stacked (each its own length); ``origin_of[a]``: row ``a``'s (-1: none).
    """
    A, T = mine[0].shape[:2]
    ref, rn, rL, rT = _stack(origins)
    which = np.asarray(origin_of, dtype=np.int64)
    got = _compare(mine, (ref, rn, rL, rT), which, cos_sin, step, True)
    out = {f"{col}_to_origin": _clean(got[:, c]) for c, col in enumerate(_COMPARED)}
    longest = np.maximum(T, rT[which]) if len(origins) else np.zeros(A)
    edit = np.where(longest > 0, got[:, 3] / np.maximum(longest, 1), 0.0)
    out["action_edit_distance_to_origin"] = _clean(np.where(which >= 0, edit, np.nan))
    return out


def _stack(behaviours: Sequence[tuple[Sequence[float], np.ndarray]]) -> tuple:
    """``(actions, joints, lengths, ticks)`` of ``(lengths, actions)`` behaviours, padded."""
    R = len(behaviours)
    rn = np.array([np.shape(a)[1] for _, a in behaviours], dtype=np.int64)
    rT = np.array([len(a) for _, a in behaviours], dtype=np.int64)
    ref = np.zeros((R, int(rT.max(initial=0)), int(rn.max(initial=0))), dtype=np.int64)
    rL = np.zeros((R, int(rn.max(initial=0))))
    for r, (lg, a) in enumerate(behaviours):
        ref[r, : rT[r], : rn[r]] = a
        rL[r, : rn[r]] = lg
    return ref, rn, rL, rT


def _compare(mine: tuple, refs: tuple, which, cos_sin, step: int, edit: bool) -> np.ndarray:
    """:func:`_compare_nb` of the rows ``(actions, joints, traces)`` against ``refs``.

    ``refs``: the references' ``(actions, joints, lengths, ticks)``; ``which[a]``: row ``a``'s
    reference (-1: none).
    """
    beh, nj, traces = mine
    ref, ref_nj, ref_lengths, ref_T = refs
    ref_traces = traces_nb(ref_lengths, ref, ref_nj, ref_T, *cos_sin)
    if ref_nj.size:
        row_ref_nj = np.where(which >= 0, ref_nj[which], 0)
    else:
        row_ref_nj = np.zeros(beh.shape[0], int)
    corr = _correspondences(nj, row_ref_nj)
    return _compare_nb(mine, (ref, ref_nj, ref_traces, ref_T), which, corr, step, edit)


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
