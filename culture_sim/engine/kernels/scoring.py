"""Scoring the candidate actions of an ALICE step: the least error ``e(A)``.

Also the history window, which extends the score beyond one tick.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from .geometry import (
    effect_distance,
    imitator_distance,
    pose_into,
    unit_code,
    wrap,
)
from .layout import uncounted


@uncounted
def history_window(i, j, ar, mo, st, geo, hw):
    """The history window of imitator ``i`` watching ``j`` (``Imitator._window``).

    Fills ``hw = (w_mdig, w_mpose, w_odig, w_sums)``: the model's summed actions (posed into
    ``w_mpose``), own summed actions, and ``w_sums = (model dx, dy, own dx, dy)`` summed oldest
    first. The memory restarts when the model's embodiment differs from the one remembered.

    Returns:
        Whether there is a window.
    """
    cos, sin = geo.cos, geo.sin
    n_angles = cos.shape[0]
    n, m_n = ar.nj[i], ar.nj[j]
    prev_act, prev_eff = mo.prev_act, mo.prev_eff
    hcnt, hmact, hmeff, hoact, hoeff = mo.hcnt, mo.hmact, mo.hmeff, mo.hoact, mo.hoeff
    if hcnt[i] == 0:
        return False
    if mo.hemb[i] != st.emb[j]:
        hcnt[i] = 0
        return False
    w_mdig, w_mpose, w_odig, w_sums = hw
    mx = 0.0
    my = 0.0
    ox = 0.0
    oy = 0.0
    for q in range(m_n):
        w_mdig[0, q] = prev_act[j, q]
    for q in range(n):
        w_odig[0, q] = 0
    for k in range(hcnt[i]):
        for q in range(m_n):
            w_mdig[0, q] += hmact[i, k, q]
        for q in range(n):
            w_odig[0, q] += hoact[i, k, q]
        mx = mx + hmeff[i, k, 0]
        my = my + hmeff[i, k, 1]
        ox = ox + hoeff[i, k, 0]
        oy = oy + hoeff[i, k, 1]
    w_sums[0] = mx + prev_eff[j, 0]
    w_sums[1] = my + prev_eff[j, 1]
    w_sums[2] = ox
    w_sums[3] = oy
    for q in range(m_n):
        w_mdig[0, q] = ((w_mdig[0, q] % n_angles) + n_angles) % n_angles
    for q in range(n):
        w_odig[0, q] = ((w_odig[0, q] % n_angles) + n_angles) % n_angles
    pose_into(ar.lengths, j, m_n, w_mdig, 0, cos, sin, w_mpose, 0, 0)
    return True


@uncounted
def remember(i, j, n, nmax, mo, prev_act, prev_eff, best_a, ex, ey, hlen_i, emb_j):
    """Append this tick to imitator ``i``'s history memory, dropping the oldest when full."""
    hcnt, hmact, hmeff, hoact, hoeff = mo.hcnt, mo.hmact, mo.hmeff, mo.hoact, mo.hoeff
    k = hcnt[i]
    if k == hlen_i:
        for kk in range(k - 1):
            for q in range(nmax):
                hmact[i, kk, q] = hmact[i, kk + 1, q]
                hoact[i, kk, q] = hoact[i, kk + 1, q]
            for q in range(2):
                hmeff[i, kk, q] = hmeff[i, kk + 1, q]
                hoeff[i, kk, q] = hoeff[i, kk + 1, q]
        k -= 1
    for q in range(nmax):
        hmact[i, k, q] = prev_act[j, q]
        hoact[i, k, q] = best_a[0, q] if q < n else 0
    hmeff[i, k, 0] = prev_eff[j, 0]
    hmeff[i, k, 1] = prev_eff[j, 1]
    hoeff[i, k, 0] = ex
    hoeff[i, k, 1] = ey
    hcnt[i] = k + 1
    mo.hemb[i] = emb_j


@nb.njit(cache=True, inline="always")
def effect_error(ex0, ey0, pose, n, tip):
    """The model's effect ``(ex0, ey0)`` against the own: ``pose[0]``'s tip less ``tip``."""
    return effect_distance(
        ex0, ey0, pose[0, 2 * (n - 1)] - tip[0], pose[0, 2 * (n - 1) + 1] - tip[1]
    )


@nb.njit(cache=True, inline="always")
def fill_candidate(c, n, n_known, ap, abase, random, uniforms, kt, lo, cand):
    """Candidate ``c`` of a step into ``cand[0]``: a known action, then the proposals.

    The first ``n_known`` are the entry's actions at ``ap[abase:]``; the rest are proposals of
    the generating mechanism: ``random``, digit ``floor(3u) - 1`` of ``uniforms[kt, lo:]``;
    else (exhaustive) every action in table order, first joint most significant.
    """
    if c < n_known:
        for q in range(n):
            cand[0, q] = ap[abase + c, q]
    elif random:
        base = lo + (c - n_known) * n
        for q in range(n):
            cand[0, q] = int(math.floor(uniforms[kt, base + q] * 3)) - 1
    else:
        code = c - n_known
        for q in range(n - 1, -1, -1):
            cand[0, q] = code % 3 - 1
            code //= 3


@nb.njit(cache=True, inline="always")
def action_error(i, j, digits, pj, ar, st, geo, p_apose, cand_a):
    """Error of imitator ``i``'s action ``digits[0]`` against model ``j``'s (posed ``p_apose``).

    Under the imitator's correspondence (:func:`imitator_distance`); with App. A's rule and
    ``pj >= 0`` (the model's action as a row of ``geo.dtab``) read from the table, at the
    imitator's first row plus the action's code (the action is then a unit action).
    """
    n, m_n = ar.nj[i], ar.nj[j]
    slot = st.cslot[i]
    if pj >= 0 and slot < 0:
        return geo.dtab[pj, geo.eoff[st.emb[i]] + unit_code(digits, 0, n)]
    pose_into(ar.lengths, i, n, digits, 0, geo.cos, geo.sin, cand_a, 0, 0)
    return imitator_distance(
        p_apose, j, m_n, cand_a, n, geo.corr_a, geo.corr_b, slot, st.creflect[i], st.cw,
        st.crow, st.cnrows,
    )  # fmt: skip


@nb.njit(cache=True, inline="always")
def pose_after(i, digits, ar, mo, geo, after, out):
    """Imitator ``i``'s arm posed, into ``out[0]``, after action ``digits[0]`` from its state."""
    n = ar.nj[i]
    n_angles = geo.cos.shape[0]
    for q in range(n):
        after[0, q] = wrap(mo.state[i, q] + digits[0, q], n_angles)
    pose_into(ar.lengths, i, n, after, 0, geo.cos, geo.sin, out, 0, 0)


@nb.njit(cache=True, inline="always")
def state_error(i, j, pose, ar, st, geo, p_spose):
    """Error of imitator ``i``'s state posed ``pose[0]`` against model ``j``'s (``p_spose``)."""
    return imitator_distance(
        p_spose, j, ar.nj[j], pose, ar.nj[i], geo.corr_a, geo.corr_b, st.cslot[i],
        st.creflect[i], st.cw, st.crow, st.cnrows,
    )  # fmt: skip


@nb.njit(cache=True, inline="always")
def window_error(i, j, cand, cand_s, tip, wts, ar, st, geo, scratch):
    """The history window's weighted error of candidate ``cand[0]`` (posed after: ``cand_s``).

    The window (:func:`history_window`, ``scratch[8]``) extended by the candidate: its summed
    own actions against the model's, its summed effects (mirrored with the correspondence);
    ``tip``: the own tip before the action. A zero weight adds exactly ``0.0``.
    """
    n, m_n = ar.nj[i], ar.nj[j]
    w_tot, w_opose = scratch[4], scratch[5]
    w_mdig, w_mpose, w_odig, w_sums = scratch[8]
    wa, ws, we, e_s = wts
    h_a = 0.0
    h_e = 0.0
    if wa != 0.0:
        for q in range(n):
            w_tot[0, q] = wrap(w_odig[0, q] + cand[0, q], geo.cos.shape[0])
        pose_into(ar.lengths, i, n, w_tot, 0, geo.cos, geo.sin, w_opose, 0, 0)
        h_a = imitator_distance(
            w_mpose, 0, m_n, w_opose, n, geo.corr_a, geo.corr_b, st.cslot[i], st.creflect[i],
            st.cw, st.crow, st.cnrows,
        )  # fmt: skip
    if we != 0.0:
        my = -w_sums[1] if st.creflect[i] else w_sums[1]
        h_e = effect_distance(
            w_sums[0],
            my,
            w_sums[2] + (cand_s[0, 2 * (n - 1)] - tip[0]),
            w_sums[3] + (cand_s[0, 2 * (n - 1) + 1] - tip[1]),
        )
    return wa * h_a + ws * e_s + we * h_e


@uncounted
def score_candidates(i, kt, entry, ap, uniforms, ar, mo, st, geo, seen, scratch):
    """The candidate with the least error ``e(A)`` of imitator ``i`` at tick ``kt`` of a block.

    ``entry = (abase, n_known, n_props)``: the candidates are the ``n_known`` actions at
    ``ap[abase:]`` (the library entry's), then ``n_props`` proposals (``st.gen[i] == 0``:
    digits from ``uniforms[kt, ar.u_offset[i]:]``; else every action in table order).
    Candidates are compared on the weighted terms only (a zero weight adds exactly ``+0.0``);
    the executed action's three terms are then completed whatever their weights. The terms
    are measured under the imitator's correspondence (``st.cslot[i] >= 0``: its matrix, the
    model's effect mirrored with ``st.creflect[i]``; else App. A's rule, the action term read
    from the action distance table when the model's action has a row, :func:`action_error`).
    With a history (``st.hlen[i] > 0``) the window (:func:`history_window`) adds its score.

    ``seen = (own, p_apose, p_spose, pidx)``: the imitator's own pose, the watched arms'
    previous actions and states posed, and those actions as rows of ``geo.dtab`` (-1: none).
    ``scratch = (cand, cand_a, after, cand_s, w_tot, w_opose, best_a, best_s, hw)``; the
    winner lands in ``best_a`` (its pose after: ``best_s``).

    Returns:
        ``(best, e, e_action, e_state, e_effect)``: the winner's candidate index and errors.
    """
    abase, n_known, n_props = entry
    own, p_apose, p_spose, pidx = seen
    cand, cand_a, after, cand_s, best_a, best_s = (
        scratch[0],
        scratch[1],
        scratch[2],
        scratch[3],
        scratch[6],
        scratch[7],
    )
    j = ar.attend[i]
    n = ar.nj[i]
    pj = pidx[j]
    ex0, ey0 = mo.prev_eff[j, 0], mo.prev_eff[j, 1]
    if st.creflect[i]:
        ey0 = -ey0
    hist = st.hlen[i] > 0 and history_window(i, j, ar, mo, st, geo, scratch[8])
    random, lo = st.gen[i] == 0, ar.u_offset[i]
    wa, ws, we = st.wts[i, 0], st.wts[i, 1], st.wts[i, 2]
    tip = (own[0, 2 * (n - 1)], own[0, 2 * (n - 1) + 1])
    best = -1
    best_score = np.inf
    best_e = np.inf
    best_ea = 0.0
    best_es = 0.0
    best_ee = 0.0
    posed_after = ws != 0.0 or we != 0.0
    for c in range(n_known + n_props):
        fill_candidate(c, n, n_known, ap, abase, random, uniforms, kt, lo, cand)
        e_a = 0.0
        e_s = 0.0
        e_e = 0.0
        if wa != 0.0:
            e_a = action_error(i, j, cand, pj, ar, st, geo, p_apose, cand_a)
        if posed_after:
            pose_after(i, cand, ar, mo, geo, after, cand_s)
            if ws != 0.0:
                e_s = state_error(i, j, cand_s, ar, st, geo, p_spose)
            if we != 0.0:
                e_e = effect_error(ex0, ey0, cand_s, n, tip)
        e = wa * e_a + ws * e_s + we * e_e
        score = e
        if hist:  # the window's score too
            score = e + window_error(
                i, j, cand, cand_s, tip, (wa, ws, we, e_s), ar, st, geo, scratch
            )
        if score < best_score:
            best = c
            best_score = score
            best_e = e
            best_ea = e_a
            best_es = e_s
            best_ee = e_e
            for q in range(n):
                best_a[0, q] = cand[0, q]
            if posed_after:
                for q in range(2 * n):
                    best_s[0, q] = cand_s[0, q]
    # the executed action's three terms, whatever their weights: those with a weight were
    # computed in the loop, the others are computed now
    if wa == 0.0:
        best_ea = action_error(i, j, best_a, pj, ar, st, geo, p_apose, cand_a)
    if not posed_after:
        pose_after(i, best_a, ar, mo, geo, after, best_s)
    if ws == 0.0:
        best_es = state_error(i, j, best_s, ar, st, geo, p_spose)
    if we == 0.0:
        best_ee = effect_error(ex0, ey0, best_s, n, tip)
    return best, best_e, best_ea, best_es, best_ee
