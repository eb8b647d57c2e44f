"""Tip traces of many behaviours at once and the Procrustes disparities of their shapes.

What the tradition labels (:mod:`~culture_sim.measures.traditions`) compare behaviours of
different joint counts by: each behaviour drawn on its own arm, its trace centred and scaled
to unit norm (a still arm has no shape), and the closed-form disparities between them.
"""

from __future__ import annotations

import numba
import numpy as np

from .metrics import cos_sin_by_degree, disparity_many, trace_into, traces_nb
from .tick_codes import read_as_is

__all__ = ["traces_many", "seed_disparities_nb", "standardise_many", "shape_disparities"]


def traces_many(
    beh: np.ndarray, lengths: np.ndarray, n_joints: np.ndarray, step: int = 10
) -> np.ndarray:
    """Tip traces of many behaviours at once: :func:`culture_sim.measures.metrics.trace` per row.

    Args:
        beh: ``(A, T, nmax)`` actions (columns beyond an arm's joints are ignored).
        lengths: ``(A, nmax)`` segment lengths.
        n_joints: ``(A,)`` joint counts.
        step: Joint angle step in degrees.

    Returns:
        ``(A, T + 1, 2)`` tip positions, start point included.

    Examples:
        >>> from culture_sim.measures import trace
        >>> b = np.array([[[10, 0, 0], [0, 10, 0]]])
        >>> bool(np.allclose(traces_many(b, np.array([[20., 20, 20]]), np.array([3]))[0],
        ...                  trace((20, 20, 20), b[0])))
        True
    """
    c, s = cos_sin_by_degree(int(step))
    nj = np.ascontiguousarray(n_joints, dtype=np.int64)
    return traces_nb(
        np.ascontiguousarray(lengths, dtype=float),
        read_as_is(beh),
        nj,
        np.full(len(nj), beh.shape[1], dtype=np.int64),
        c,
        s,
    )


@numba.njit(cache=True)
def seed_disparities_nb(beh, lengths, n_joints, rows, cos_d, sin_d, seed_std, seed_still):
    """``(len(rows), K)`` disparities of agents ``rows`` of a batch to ``K`` seed traces.

    Per agent of rows: its trace (as :func:`traces_many`), standardised (as
    :func:`standardise_many`), and the closed-form Procrustes disparity to each standardised
    seed trace (as :func:`shape_disparities`), in one compiled pass.
    """
    # pragma: no cover - compiled
    A, T, nmax = beh.shape
    K, P = seed_std.shape[0], seed_std.shape[1]
    out = np.empty((rows.shape[0], K))
    tr = np.empty((T + 1, 2))
    state = np.zeros(nmax, dtype=np.int64)
    for r in range(rows.shape[0]):
        a = rows[r]
        n = n_joints[a]
        trace_into(lengths[a, :n], beh[a, :, :n], cos_d, sin_d, state, tr)
        mx = 0.0
        my = 0.0
        scale = 1.0
        for t in range(P):
            mx += tr[t, 0]
            my += tr[t, 1]
            scale = max(scale, abs(tr[t, 0]), abs(tr[t, 1]))
        mx /= P
        my /= P
        norm = 0.0
        for t in range(P):
            norm += (tr[t, 0] - mx) ** 2 + (tr[t, 1] - my) ** 2
        norm = np.sqrt(norm)
        still = norm <= 1e-9 * scale
        for k in range(K):
            if still or seed_still[k]:
                out[r, k] = 0.0 if (still and seed_still[k]) else 1.0
                continue
            m00 = 0.0
            m01 = 0.0
            m10 = 0.0
            m11 = 0.0
            for t in range(P):
                ax = (tr[t, 0] - mx) / norm
                ay = (tr[t, 1] - my) / norm
                m00 += ax * seed_std[k, t, 0]
                m01 += ax * seed_std[k, t, 1]
                m10 += ay * seed_std[k, t, 0]
                m11 += ay * seed_std[k, t, 1]
            d = 1.0 - (m00 * m00 + m01 * m01 + m10 * m10 + m11 * m11)
            d -= 2.0 * abs(m00 * m11 - m01 * m10)
            out[r, k] = min(1.0, max(0.0, d))
    return out


def standardise_many(tr: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Centred traces of unit norm ``(A, P, 2)`` and whether each is a still arm (no shape)."""
    c = tr - tr.mean(axis=1, keepdims=True)
    norm = np.sqrt((c * c).sum(axis=(1, 2)))
    scale = np.maximum(1.0, np.abs(tr).max(axis=(1, 2)))
    still = norm <= 1e-9 * scale
    return np.where(still[:, None, None], 0.0, c / np.where(still, 1.0, norm)[:, None, None]), still


def shape_disparities(sa, still_a, sb, still_b) -> np.ndarray:
    """``(g, h)`` closed-form Procrustes disparities with the still-arm conventions."""
    d = disparity_many(sa, sb)
    a, b = still_a[:, None], still_b[None, :]
    return np.where(a & b, 0.0, np.where(a | b, 1.0, d))
