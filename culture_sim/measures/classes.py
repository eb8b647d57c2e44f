"""Behaviour classes: the traditions a set of behaviours forms (docs/measures.md).

:func:`behaviour_classes` labels ``(lengths, actions)`` behaviours: the same class when their
actions agree up to a cyclic shift or repeat the same cycle (equal joint counts,
:mod:`~culture_sim.measures.periods`), or when the Procrustes disparity of their traces is
below a threshold (different joint counts); the classes are the connected components of that
relation, held in a union-find forest (:func:`unite_nb`, :func:`roots_nb`). Traces of
different joint counts are compared through a k-d tree of rotation-free features of their
shapes, so the cost grows with the pairs of similar shapes rather than with all pairs.
"""

from __future__ import annotations

from collections.abc import Sequence

import numba
import numpy as np

from .metrics import TRADITION_THRESHOLD, action_codes, cos_sin_by_degree, trace_nb
from .periods import rotation_keys_nb

__all__ = [
    "KEY_CHUNK",
    "PIVOTS",
    "DIMS",
    "behaviour_classes",
    "exact_key",
    "code_bytes",
    "unite_nb",
    "roots_nb",
]


@numba.njit(cache=True)
def _std_traces_nb(beh, lengths, cos_d, sin_d):  # pragma: no cover - compiled
    # per row of beh (R, P - 1, n): its trace (as trace_nb) centred and scaled to unit norm
    # (as standardise), and whether it is a still arm
    R, T, n = beh.shape
    std = np.zeros((R, T + 1, 2))
    still = np.zeros(R, dtype=np.bool_)
    for r in range(R):
        tr = trace_nb(lengths[r], beh[r], cos_d, sin_d)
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
    :data:`PIVOTS` rows' projectors), so two rows' features are never farther apart than
    their projectors: pairs whose features are farther than the threshold's distance cannot
    fit well enough, whatever the directions.
    """
    m = rows.size
    pivots = std[rows[np.linspace(0, m - 1, min(PIVOTS, m)).astype(np.int64)]]
    gram = _pivot_fits(pivots, np.arange(len(pivots)), pivots)[0]
    w, v = np.linalg.eigh(gram)
    keep = w > 1e-6 * w.max()  # independent directions, well conditioned
    basis = v[:, keep] / np.sqrt(w[keep])  # projectors' coordinates = fits @ basis
    sample = _pivot_fits(std, rows[:: max(1, m // KEY_CHUNK)], pivots)[0] @ basis
    sample -= sample.mean(axis=0)
    _, axes = np.linalg.eigh(sample.T @ sample)  # principal directions, the widest last
    basis = basis @ axes[:, ::-1][:, :DIMS]
    f, mirrored = np.empty((m, basis.shape[1])), np.empty((m, basis.shape[1]))
    for lo in range(0, m, KEY_CHUNK):
        fits, fits_mirrored = _pivot_fits(std, rows[lo : lo + KEY_CHUNK], pivots)
        f[lo : lo + KEY_CHUNK] = fits @ basis
        mirrored[lo : lo + KEY_CHUNK] = fits_mirrored @ basis
    return f, mirrored


#: Pivot traces and feature dimensions of :func:`_shape_features`.
PIVOTS, DIMS = 64, 16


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
    """The root of every node of the union-find forest ``parent`` (paths halved on the way)."""
    return np.array([_find_nb(parent, i) for i in range(parent.size)], dtype=np.int64)


@numba.njit(cache=True)
def unite_nb(parent, pairs):  # pragma: no cover - compiled
    """Unites the two nodes of each row of ``pairs`` in the forest ``parent`` (smaller root)."""
    for r in range(pairs.shape[0]):
        a, b = _find_nb(parent, pairs[r, 0]), _find_nb(parent, pairs[r, 1])
        if a != b:
            parent[max(a, b)] = min(a, b)


#: Behaviours of one shape whose cyclic keys :func:`behaviour_classes` computes at once.
KEY_CHUNK = 8192


def code_bytes(codes: np.ndarray, lengths: np.ndarray) -> list[bytes]:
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


def exact_key(actions) -> tuple:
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
    if len(behaviours) <= 1:  # no behaviour, or one class
        return np.zeros(len(behaviours), dtype=np.int64)
    # identical action arrays first (a converged population has few), then cyclic classes
    exact_of, firsts = _exact_classes(behaviours)
    group_of_exact, reps, links = _cyclic_groups(*_rotation_keys(behaviours, firsts, step))
    group = group_of_exact[exact_of]
    parent = np.arange(len(reps), dtype=np.int64)
    unite_nb(parent, np.array(links, dtype=np.int64).reshape(-1, 2))
    rep_joints = np.array([np.shape(behaviours[r][1])[1] for r in reps], dtype=np.int64)
    if len(set(rep_joints.tolist())) > 1:
        std, still = _rep_traces(behaviours, reps, rep_joints, step)
        _link_shapes(std, still, rep_joints, parent, float(threshold))
    root = roots_nb(parent)[group]
    _, first = np.unique(root, return_index=True)
    order = np.empty(len(reps), dtype=np.int64)
    order[root[np.sort(first)]] = np.arange(first.size)
    return order[root]


def _exact_classes(behaviours) -> tuple[np.ndarray, list[int]]:
    """Per behaviour, the index of its identical-actions class; each class's first member."""
    exact: dict = {}  # (its keys: a copy of every distinct behaviour, freed on return)
    exact_of = np.empty(len(behaviours), dtype=np.int64)
    for i, (_, acts) in enumerate(behaviours):
        exact_of[i] = exact.setdefault(exact_key(acts), len(exact))
    return exact_of, np.unique(exact_of, return_index=True)[1].tolist()


def _rotation_keys(behaviours, firsts: list[int], step: int) -> tuple[list, list, list, list]:
    """``firsts``, their joint counts, :func:`cyclic_key`'s and :func:`cycle_key`'s keys (bytes).

    The keys of all behaviours of one shape are computed at once (a chunk at a time: bounded
    int64 copies); the cycle key is ``None`` where nothing repeats.
    """
    shapes = [np.shape(behaviours[i][1]) for i in firsts]
    joints = [s[1] if len(s) == 2 else 0 for s in shapes]
    whole: list[bytes] = [b""] * len(firsts)
    cycle: list[bytes | None] = [None] * len(firsts)
    for shape in set(shapes):
        if len(shape) != 2 or 0 in shape:
            continue  # no ticks: the empty key, no cycle
        rows = [e for e, s in enumerate(shapes) if s == shape]
        for lo in range(0, len(rows), KEY_CHUNK):
            part = rows[lo : lo + KEY_CHUNK]
            acts = np.stack([np.asarray(behaviours[firsts[e]][1], dtype=np.int64) for e in part])
            w, period, c = rotation_keys_nb(np.ascontiguousarray(action_codes(acts, step)))
            w_keys = code_bytes(w, np.full(len(part), shape[0]))
            c_keys = code_bytes(c, period)
            for r, e in enumerate(part):
                whole[e] = w_keys[r]
                if 2 * period[r] <= shape[0]:
                    cycle[e] = c_keys[r]
    return firsts, joints, whole, cycle


def _cyclic_groups(firsts, joints, whole, cycle) -> tuple[np.ndarray, list[int], list]:
    """The cyclic class of each exact class, each cyclic class's first behaviour, and links.

    Two exact classes are one cyclic class when their joint counts and :func:`cyclic_key`
    keys are equal; the links join cyclic classes that repeat the same cycle.
    """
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
    return group_of_exact, reps, links


def _rep_traces(behaviours, reps: list[int], rep_joints: np.ndarray, step: int) -> tuple:
    """The standardised traces of the representatives over their common ticks, and stills."""
    P = min(len(behaviours[r][1]) for r in reps) + 1
    std = np.zeros((len(reps), P, 2))
    still = np.zeros(len(reps), dtype=bool)
    cos_d, sin_d = cos_sin_by_degree(int(step))
    for nj in set(rep_joints.tolist()):
        every = np.nonzero(rep_joints == nj)[0]
        for lo in range(0, every.size, KEY_CHUNK):  # bounded int64 copies, as the keys
            rows = every[lo : lo + KEY_CHUNK]
            acts = np.stack([np.asarray(behaviours[reps[r]][1])[: P - 1] for r in rows])
            lengths = np.array([behaviours[reps[r]][0] for r in rows], dtype=float)
            std[rows], still[rows] = _std_traces_nb(acts.astype(np.int64), lengths, cos_d, sin_d)
    return std, still
