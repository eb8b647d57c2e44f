"""Posing arms and measuring distances between poses, inside the compiled kernels."""

from __future__ import annotations

import math

import numba as nb
import numpy as np


@nb.njit(cache=True, inline="always")
def wrap(k, n_angles):
    """``k mod n_angles`` for ``k`` in ``[-n_angles, 2 n_angles)`` (no integer division)."""
    if k >= n_angles:
        return k - n_angles
    if k < 0:
        return k + n_angles
    return k


@nb.njit(cache=True, inline="always")
def unit_code(digits, row, n):
    """``sum((d_q + 1) * 3**q)`` over a unit action's digits ``d_q`` (each -1, 0 or 1), else -1."""
    c = 0
    w = 1
    for q in range(n):
        d = digits[row, q]
        if d < -1 or d > 1:
            return -1
        c += (d + 1) * w
        w *= 3
    return c


@nb.njit(cache=True, inline="always")
def pose_into(lengths, i, n, digits, drow, cos, sin, out, orow, off):
    """Joint ends of arm ``i`` (``n`` joints) posed at ``digits[drow]`` into ``out[orow, off:]``.

    ``digits`` hold angles in units of the step (states in ``[0, n_angles)``, actions in
    ``{-1, 0, 1}``); ``out`` receives ``x0, y0, x1, y1, ...``.
    """
    n_angles = cos.shape[0]
    k = 0
    x = 0.0
    y = 0.0
    for q in range(n):
        k = wrap(k + digits[drow, q], n_angles)
        length = lengths[i, q]
        x = x + length * cos[k]
        y = y + length * sin[k]
        out[orow, off + 2 * q] = x
        out[orow, off + 2 * q + 1] = y


@nb.njit(cache=True, inline="always")
def distance_between_poses(a, ra, oa, na, b, rb, ob, nbj, corr_a, corr_b):
    """Mean distance between corresponding joint ends (as library.posed_distance)."""
    m = na if na < nbj else nbj
    total = 0.0
    same = na == nbj
    for q in range(m):
        ia = q
        ib = q
        if not same:
            ia = corr_a[na, nbj, q]
            ib = corr_b[na, nbj, q]
        dx = a[ra, oa + 2 * ia] - b[rb, ob + 2 * ib]
        dy = a[ra, oa + 2 * ia + 1] - b[rb, ob + 2 * ib + 1]
        total = total + math.sqrt(dx * dx + dy * dy)
    return total / m


@nb.njit(cache=True, inline="always")
def mapping_of(st, i):
    """Imitator ``i``'s ``mapping`` for :func:`imitator_distance`, from the settings ``st``."""
    return st.cslot[i], st.creflect[i], st.cw, st.crow, st.cnrows


@nb.njit(cache=True, inline="always")
def imitator_distance(a, ra, na, b, rb, nbj, corr_a, corr_b, mapping):
    """Model pose ``a[ra]`` (``na`` joints) against imitator pose ``b[rb]`` under its mapping.

    ``mapping = (slot, reflect, cw, crow, cnrows)``: the imitator's correspondence slot and
    mirror, and the settings' matrices (:class:`.layout.Settings`). ``slot < 0``: App. A's
    rule (:func:`distance_between_poses`); else the correspondence matrix of ``slot`` (as
    ``library.corresponded_distance``: targets from the non-zero weights in column order, y
    negated when ``reflect``).
    """
    slot, reflect, cw, crow, cnrows = mapping
    if slot < 0:
        return distance_between_poses(a, ra, 0, na, b, rb, 0, nbj, corr_a, corr_b)
    nr = cnrows[slot, na]
    total = 0.0
    for k in range(nr):
        i = crow[slot, na, k]
        tx = 0.0
        ty = 0.0
        for j in range(na):
            w = cw[slot, na, i, j]
            if w != 0.0:
                tx = tx + w * a[ra, 2 * j]
                ty = ty + w * a[ra, 2 * j + 1]
        if reflect:
            ty = -ty
        dx = tx - b[rb, 2 * i]
        dy = ty - b[rb, 2 * i + 1]
        total = total + math.sqrt(dx * dx + dy * dy)
    return total / nr


@nb.njit(cache=True, inline="always")
def effect_distance(ex, ey, fx, fy):
    """Euclidean distance between two tip displacements."""
    dx = ex - fx
    dy = ey - fy
    return math.sqrt(dx * dx + dy * dy)


@nb.njit(cache=True)
def grow_rows(a, need):
    """``a`` with at least ``need`` rows (doubling), the old rows copied."""
    n = a.shape[0]
    if need <= n:
        return a
    m = max(2 * n, need, 64)
    b = np.zeros((m, a.shape[1]), a.dtype)
    b[:n] = a
    return b


@nb.njit(cache=True)
def repose_own(lengths, i, n, lib, cos, sin):
    """Pose the own states of agent ``i``'s keys with its current lengths."""
    n_angles = cos.shape[0]
    o_own = lib.ioff[2]
    o_opose = lib.foff[3]
    ki, kf = lib.ki, lib.kf
    for r in range(lib.kbase[i], lib.kbase[i] + lib.kcount[i]):
        k = 0
        x = 0.0
        y = 0.0
        for q in range(n):
            k = wrap(k + ki[r, o_own + q], n_angles)
            x = x + lengths[i, q] * cos[k]
            y = y + lengths[i, q] * sin[k]
            kf[r, o_opose + 2 * q] = x
            kf[r, o_opose + 2 * q + 1] = y


# --- granularity: segments of model actions answered by sequences (alice/segments.py) -------
@nb.njit(cache=True, inline="always")
def pose_any(lengths, i, n, digits, drow, cos, sin, out, orow, off):
    """:func:`pose_into` for any integer digits (a tick's sum of several actions)."""
    n_angles = cos.shape[0]
    k = 0
    x = 0.0
    y = 0.0
    for q in range(n):
        k = ((k + digits[drow, q]) % n_angles + n_angles) % n_angles
        length = lengths[i, q]
        x = x + length * cos[k]
        y = y + length * sin[k]
        out[orow, off + 2 * q] = x
        out[orow, off + 2 * q + 1] = y
