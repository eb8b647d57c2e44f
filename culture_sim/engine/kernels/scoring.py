"""Scoring the candidate actions of an ALICE step: the least error ``e(A)``.

Also the history window, which extends the score beyond one tick.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from .geometry import (
    distance_between_poses,
    effect_distance,
    imitator_distance,
    pose_into,
    unit_code,
    wrap,
)
from .layout import uncounted


@uncounted
def history_window(i, j, n, m_n, lengths, cos, sin, mo, prev_act, prev_eff, emb_j, hw):
    """The history window of imitator ``i`` watching ``j`` (``Imitator._window``).

    Fills ``hw = (w_mdig, w_mpose, w_odig, w_sums)``: the model's summed actions (posed into
    ``w_mpose``), own summed actions, and ``w_sums = (model dx, dy, own dx, dy)`` summed oldest
    first. The memory restarts when the model's embodiment differs from the one remembered.

    Returns:
        Whether there is a window.
    """
    n_angles = cos.shape[0]
    hcnt, hemb, hmact, hmeff, hoact, hoeff = (
        mo.hcnt,
        mo.hemb,
        mo.hmact,
        mo.hmeff,
        mo.hoact,
        mo.hoeff,
    )
    if hcnt[i] == 0:
        return False
    if hemb[i] != emb_j:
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
    pose_into(lengths, j, m_n, w_mdig, 0, cos, sin, w_mpose, 0, 0)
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


@uncounted
def score_candidates(
    i,
    j,
    n,
    m_n,
    wts,
    candidates,
    ap,
    abase,
    n_known,
    random,
    uniforms,
    kt,
    lo,
    state,
    own,
    ex0,
    ey0,
    p_apose,
    p_spose,
    lengths,
    cos,
    sin,
    corr_a,
    corr_b,
    scratch,
    pj,
    irow,
    dtab,
):
    """The candidate with the least error ``e(A)``, into ``best_a`` (its pose: ``best_s``).

    The candidates are the entry's ``n_known`` actions at ``ap[abase:]``, then proposals
    (``random``: digits from ``uniforms[kt, lo:]``; else every action in table order).
    Candidates are compared on the weighted terms only (a zero weight adds exactly ``+0.0``);
    the executed action's three terms are then completed whatever their weights. With
    ``pj >= 0`` (the model's action as a row of ``dtab``) the action term is read from the
    table, at ``irow`` (the imitator's first row) plus the candidate's code: candidates are
    unit actions. ``scratch``: ``(cand, cand_a, after, cand_s, best_a, best_s)``.

    Returns:
        ``(best, e, e_action, e_state, e_effect)``: the winner's candidate index and errors.
    """
    n_angles = cos.shape[0]
    cand, cand_a, after, cand_s, best_a, best_s = scratch
    wa, ws, we = wts[i, 0], wts[i, 1], wts[i, 2]
    own_x, own_y = own[0, 2 * (n - 1)], own[0, 2 * (n - 1) + 1]
    best = -1
    best_e = np.inf
    best_ea = 0.0
    best_es = 0.0
    best_ee = 0.0
    posed_after = ws != 0.0 or we != 0.0
    for c in range(candidates):
        fill_candidate(c, n, n_known, ap, abase, random, uniforms, kt, lo, cand)
        e_a = 0.0
        e_s = 0.0
        e_e = 0.0
        if wa != 0.0:
            if pj >= 0:
                e_a = dtab[pj, irow + unit_code(cand, 0, n)]
            else:
                pose_into(lengths, i, n, cand, 0, cos, sin, cand_a, 0, 0)
                e_a = distance_between_poses(p_apose, j, 0, m_n, cand_a, 0, 0, n, corr_a, corr_b)
        if posed_after:
            for q in range(n):
                after[0, q] = wrap(state[i, q] + cand[0, q], n_angles)
            pose_into(lengths, i, n, after, 0, cos, sin, cand_s, 0, 0)
            if ws != 0.0:
                e_s = distance_between_poses(p_spose, j, 0, m_n, cand_s, 0, 0, n, corr_a, corr_b)
            if we != 0.0:
                ex = cand_s[0, 2 * (n - 1)] - own_x
                ey = cand_s[0, 2 * (n - 1) + 1] - own_y
                e_e = effect_distance(ex0, ey0, ex, ey)
        e = wa * e_a + ws * e_s + we * e_e
        if e < best_e:
            best = c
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
        if pj >= 0:
            best_ea = dtab[pj, irow + unit_code(best_a, 0, n)]
        else:
            pose_into(lengths, i, n, best_a, 0, cos, sin, cand_a, 0, 0)
            best_ea = distance_between_poses(p_apose, j, 0, m_n, cand_a, 0, 0, n, corr_a, corr_b)
    if not posed_after:
        for q in range(n):
            after[0, q] = wrap(state[i, q] + best_a[0, q], n_angles)
        pose_into(lengths, i, n, after, 0, cos, sin, best_s, 0, 0)
    if ws == 0.0:
        best_es = distance_between_poses(p_spose, j, 0, m_n, best_s, 0, 0, n, corr_a, corr_b)
    if we == 0.0:
        ex = best_s[0, 2 * (n - 1)] - own_x
        ey = best_s[0, 2 * (n - 1) + 1] - own_y
        best_ee = effect_distance(ex0, ey0, ex, ey)
    return best, best_e, best_ea, best_es, best_ee


@uncounted
def score_candidates_beyond(
    i,
    j,
    n,
    m_n,
    wts,
    candidates,
    ap,
    abase,
    n_known,
    random,
    uniforms,
    kt,
    lo,
    state,
    own,
    ex0,
    ey0,
    p_apose,
    p_spose,
    lengths,
    cos,
    sin,
    corr_a,
    corr_b,
    scratch,
    cm,
    hist,
    hw,
):
    """The candidate with the least error ``e(A)``, into ``best_a`` (its pose: ``best_s``).

    The candidates are the entry's ``n_known`` actions at ``ap[abase:]``, then proposals
    (``random``: digits from ``uniforms[kt, lo:]``; else every action in table order).
    Candidates are compared on the weighted terms only (a zero weight adds exactly ``+0.0``);
    the executed action's three terms are then completed whatever their weights. ``cm``: the
    imitator's correspondence (:func:`imitator_distance`; ``ex0, ey0`` come mirrored already);
    with ``hist`` the history window ``hw`` (:func:`history_window`) adds its score.

    Returns:
        ``(best, e, e_action, e_state, e_effect)``: the winner's candidate index and errors.
    """
    n_angles = cos.shape[0]
    cand, cand_a, after, cand_s, w_tot, w_opose, best_a, best_s = scratch
    cslot, creflect, cw, crow, cnrows = cm
    slot, refl = cslot[i], creflect[i]
    w_mdig, w_mpose, w_odig, w_sums = hw
    wa, ws, we = wts[i, 0], wts[i, 1], wts[i, 2]
    own_x, own_y = own[0, 2 * (n - 1)], own[0, 2 * (n - 1) + 1]
    best = -1
    best_score = np.inf
    best_e = np.inf
    best_ea = 0.0
    best_es = 0.0
    best_ee = 0.0
    posed_after = ws != 0.0 or we != 0.0
    for c in range(candidates):
        fill_candidate(c, n, n_known, ap, abase, random, uniforms, kt, lo, cand)
        e_a = 0.0
        e_s = 0.0
        e_e = 0.0
        if wa != 0.0:
            pose_into(lengths, i, n, cand, 0, cos, sin, cand_a, 0, 0)
            e_a = imitator_distance(
                p_apose, j, m_n, cand_a, n, corr_a, corr_b, slot, refl, cw, crow, cnrows
            )
        if posed_after:
            for q in range(n):
                after[0, q] = wrap(state[i, q] + cand[0, q], n_angles)
            pose_into(lengths, i, n, after, 0, cos, sin, cand_s, 0, 0)
            if ws != 0.0:
                e_s = imitator_distance(
                    p_spose, j, m_n, cand_s, n, corr_a, corr_b, slot, refl, cw, crow, cnrows
                )
            if we != 0.0:
                ex = cand_s[0, 2 * (n - 1)] - own_x
                ey = cand_s[0, 2 * (n - 1) + 1] - own_y
                e_e = effect_distance(ex0, ey0, ex, ey)
        e = wa * e_a + ws * e_s + we * e_e
        score = e
        if hist:  # the window's score too (a zero weight adds exactly 0.0)
            h_a = 0.0
            h_e = 0.0
            if wa != 0.0:
                for q in range(n):
                    w_tot[0, q] = wrap(w_odig[0, q] + cand[0, q], n_angles)
                pose_into(lengths, i, n, w_tot, 0, cos, sin, w_opose, 0, 0)
                h_a = imitator_distance(
                    w_mpose, 0, m_n, w_opose, n, corr_a, corr_b, slot, refl, cw, crow, cnrows
                )
            if we != 0.0:
                my = -w_sums[1] if refl else w_sums[1]
                h_e = effect_distance(
                    w_sums[0],
                    my,
                    w_sums[2] + (cand_s[0, 2 * (n - 1)] - own_x),
                    w_sums[3] + (cand_s[0, 2 * (n - 1) + 1] - own_y),
                )
            score = e + (wa * h_a + ws * e_s + we * h_e)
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
        pose_into(lengths, i, n, best_a, 0, cos, sin, cand_a, 0, 0)
        best_ea = imitator_distance(
            p_apose, j, m_n, cand_a, n, corr_a, corr_b, slot, refl, cw, crow, cnrows
        )
    if not posed_after:
        for q in range(n):
            after[0, q] = wrap(state[i, q] + best_a[0, q], n_angles)
        pose_into(lengths, i, n, after, 0, cos, sin, best_s, 0, 0)
    if ws == 0.0:
        best_es = imitator_distance(
            p_spose, j, m_n, best_s, n, corr_a, corr_b, slot, refl, cw, crow, cnrows
        )
    if we == 0.0:
        ex = best_s[0, 2 * (n - 1)] - own_x
        ey = best_s[0, 2 * (n - 1) + 1] - own_y
        best_ee = effect_distance(ex0, ey0, ex, ey)
    return best, best_e, best_ea, best_es, best_ee
