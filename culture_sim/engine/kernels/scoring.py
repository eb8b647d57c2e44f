"""Scoring the candidate actions of an ALICE step: the least error ``e(A)``.

Also the history window, which extends the score beyond one tick.

The scorer's scratch rows (``scratch = (ints, floats, w_sums, best_a, best_s)``): ``ints``
(5, nmax) holds the candidate, its state after, the window's own actions with it, the
window's model and own actions (rows ``I_CAND .. I_WODIG``); ``floats`` (4, 2 nmax) the
candidate's pose, the pose after it, the window's own and model poses (``F_CPOSE ..
F_WMPOSE``); ``w_sums`` (4,) the window's summed effects; the winner lands in ``best_a``
(1, nmax), its pose after in ``best_s`` (1, 2 nmax). One array per kind, not one per
row: every array passed to a called kernel costs a few words of the call.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from .geometry import (
    effect_distance,
    imitator_distance,
    mapping_of,
    pose_into,
    unit_code,
    wrap,
)
from .layout import uncounted

I_CAND, I_AFTER, I_WTOT, I_WMDIG, I_WODIG = 0, 1, 2, 3, 4


F_CPOSE, F_SPOSE, F_WOPOSE, F_WMPOSE = 0, 1, 2, 3


@uncounted
def history_window(i, j, n, m_n, lengths, mo, geo, emb_j, scratch):
    """The history window of imitator ``i`` watching ``j`` (``Imitator._window``).

    Fills the window rows of ``scratch`` (see the module): the model's summed actions (posed
    into ``F_WMPOSE``), own summed actions, and ``w_sums = (model dx, dy, own dx, dy)`` summed
    oldest first. The memory restarts when the model's embodiment ``emb_j`` differs from the
    one remembered.

    Returns:
        Whether there is a window.
    """
    cos, sin = geo.cos, geo.sin
    n_angles = cos.shape[0]
    prev_act, prev_eff = mo.prev_act, mo.prev_eff
    hcnt, hmact, hmeff, hoact, hoeff = mo.hcnt, mo.hmact, mo.hmeff, mo.hoact, mo.hoeff
    if hcnt[i] == 0:
        return False
    if mo.hemb[i] != emb_j:
        hcnt[i] = 0
        return False
    ints, floats, w_sums = scratch[0], scratch[1], scratch[2]
    mx = 0.0
    my = 0.0
    ox = 0.0
    oy = 0.0
    for q in range(m_n):
        ints[I_WMDIG, q] = prev_act[j, q]
    for q in range(n):
        ints[I_WODIG, q] = 0
    for k in range(hcnt[i]):
        for q in range(m_n):
            ints[I_WMDIG, q] += hmact[i, k, q]
        for q in range(n):
            ints[I_WODIG, q] += hoact[i, k, q]
        mx = mx + hmeff[i, k, 0]
        my = my + hmeff[i, k, 1]
        ox = ox + hoeff[i, k, 0]
        oy = oy + hoeff[i, k, 1]
    w_sums[0] = mx + prev_eff[j, 0]
    w_sums[1] = my + prev_eff[j, 1]
    w_sums[2] = ox
    w_sums[3] = oy
    for q in range(m_n):
        ints[I_WMDIG, q] = ((ints[I_WMDIG, q] % n_angles) + n_angles) % n_angles
    for q in range(n):
        ints[I_WODIG, q] = ((ints[I_WODIG, q] % n_angles) + n_angles) % n_angles
    pose_into(lengths, j, m_n, ints, I_WMDIG, cos, sin, floats, F_WMPOSE, 0)
    return True


@nb.njit(cache=True, inline="always")
def history_slot(mo, i, hlen_i):
    """The entry of imitator ``i``'s history memory to write next (``hlen_i`` entries at most).

    When the memory is full, its entries move one down and the oldest is dropped.
    """
    k = mo.hcnt[i]
    if k == hlen_i:
        for kk in range(k - 1):
            for q in range(mo.hmact.shape[2]):
                mo.hmact[i, kk, q] = mo.hmact[i, kk + 1, q]
                mo.hoact[i, kk, q] = mo.hoact[i, kk + 1, q]
            for q in range(2):
                mo.hmeff[i, kk, q] = mo.hmeff[i, kk + 1, q]
                mo.hoeff[i, kk, q] = mo.hoeff[i, kk + 1, q]
        k -= 1
    return k


@uncounted
def remember(step, mo, best_a, eff):
    """Append this tick to imitator ``i``'s history memory, dropping the oldest when full.

    ``step = (i, j, n, hlen_i, emb_j)``: imitator ``i`` (``n`` joints, a memory of ``hlen_i``
    ticks) watching ``j`` (embodiment ``emb_j``); what it remembers: ``j``'s previous action
    and effect (``mo``'s), its own chosen action ``best_a`` and the effect ``eff = (ex, ey)``.
    """
    i, j, n, hlen_i, emb_j = step
    ex, ey = eff
    nmax = mo.hmact.shape[2]
    prev_act, prev_eff = mo.prev_act, mo.prev_eff
    hcnt, hmact, hmeff, hoact, hoeff = mo.hcnt, mo.hmact, mo.hmeff, mo.hoact, mo.hoeff
    k = history_slot(mo, i, hlen_i)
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
def fill_candidate(c, n, entry, ap, random, uniforms, kt, cand, row):
    """Candidate ``c`` of a step into ``cand[row]``: a known action, then the proposals.

    ``entry = (abase, n_known, n_props, lo)`` (:func:`score_candidates`): the first
    ``n_known`` are the entry's actions at ``ap[abase:]``; the rest are proposals of the
    generating mechanism: ``random``, digit ``floor(3u) - 1`` of ``uniforms[kt, lo:]``; else
    (exhaustive) every action in table order, first joint most significant.
    """
    abase, n_known, lo = entry[0], entry[1], entry[3]
    if c < n_known:
        for q in range(n):
            cand[row, q] = ap[abase + c, q]
    elif random:
        base = lo + (c - n_known) * n
        for q in range(n):
            cand[row, q] = int(math.floor(uniforms[kt, base + q] * 3)) - 1
    else:
        code = c - n_known
        for q in range(n - 1, -1, -1):
            cand[row, q] = code % 3 - 1
            code //= 3


@nb.njit(cache=True, inline="always")
def action_error(step, digits, drow, first, mapping, geo, arm, scratch):
    """Error of imitator ``i``'s action ``digits[drow]`` against model ``j``'s.

    ``step``: :func:`score_candidates`'s. Under the imitator's ``mapping``
    (:func:`imitator_distance`); read from the action distance table when ``first >= 0``: at
    row ``pj`` (the model's action), column ``first`` (the imitator's first row) plus the
    action's code (the action is then a unit action).
    """
    i, j, n, m_n, pj = step[0], step[1], step[2], step[3], step[5]
    if first >= 0:
        return geo.dtab[pj, first + unit_code(digits, drow, n)]
    floats = scratch[1]
    pose_into(arm[0], i, n, digits, drow, geo.cos, geo.sin, floats, F_CPOSE, 0)
    return imitator_distance(arm[3], j, m_n, floats, F_CPOSE, n, geo.corr_a, geo.corr_b, mapping)


@nb.njit(cache=True, inline="always")
def pose_after(i, n, digits, drow, geo, arm, scratch, out, orow):
    """Imitator ``i``'s arm posed, into ``out[orow]``, after ``digits[drow]`` from its state."""
    n_angles = geo.cos.shape[0]
    ints, state = scratch[0], arm[1]
    for q in range(n):
        ints[I_AFTER, q] = wrap(state[i, q] + digits[drow, q], n_angles)
    pose_into(arm[0], i, n, ints, I_AFTER, geo.cos, geo.sin, out, orow, 0)


@nb.njit(cache=True, inline="always")
def state_error(step, pose, prow, mapping, geo, arm):
    """Error of imitator ``i``'s state posed ``pose[prow]`` against model ``j``'s."""
    j, n, m_n = step[1], step[2], step[3]
    return imitator_distance(arm[4], j, m_n, pose, prow, n, geo.corr_a, geo.corr_b, mapping)


@nb.njit(cache=True, inline="always")
def effect_error(ex0, ey0, pose, prow, n, tip):
    """The model's effect ``(ex0, ey0)`` against the own: ``pose[prow]``'s tip less ``tip``."""
    return effect_distance(
        ex0, ey0, pose[prow, 2 * (n - 1)] - tip[0], pose[prow, 2 * (n - 1) + 1] - tip[1]
    )


@nb.njit(cache=True, inline="always")
def window_error(i, n, m_n, tip, wts, mapping, geo, arm, scratch):
    """The history window's weighted error with the candidate (``scratch``'s ``I_CAND``).

    The window (:func:`history_window`) extended by the candidate: its summed own actions
    against the model's, its summed effects (mirrored with the correspondence) with the
    candidate's pose after (``F_SPOSE``); ``tip``: the own tip before the action;
    ``wts = (wa, ws, we, e_s)``. A zero weight adds exactly ``0.0``.
    """
    ints, floats, w_sums = scratch[0], scratch[1], scratch[2]
    wa, ws, we, e_s = wts
    h_a = 0.0
    h_e = 0.0
    if wa != 0.0:
        for q in range(n):
            ints[I_WTOT, q] = wrap(ints[I_WODIG, q] + ints[I_CAND, q], geo.cos.shape[0])
        pose_into(arm[0], i, n, ints, I_WTOT, geo.cos, geo.sin, floats, F_WOPOSE, 0)
        h_a = imitator_distance(
            floats, F_WMPOSE, m_n, floats, F_WOPOSE, n, geo.corr_a, geo.corr_b, mapping
        )
    if we != 0.0:
        my = -w_sums[1] if mapping[1] else w_sums[1]
        h_e = effect_distance(
            w_sums[0],
            my,
            w_sums[2] + (floats[F_SPOSE, 2 * (n - 1)] - tip[0]),
            w_sums[3] + (floats[F_SPOSE, 2 * (n - 1) + 1] - tip[1]),
        )
    return wa * h_a + ws * e_s + we * h_e


@uncounted
def score_candidates(step, entry, ap, uniforms, st, geo, arm, scratch, beyond_paper):
    """The candidate with the least error ``e(A)`` of an imitator step.

    ``step = (i, j, n, m_n, kt, pj, hist)``: imitator ``i`` (``n`` joints) watching ``j``
    (``m_n``) at tick ``kt`` of the block, ``j``'s action as a row of ``geo.dtab`` (``pj``,
    -1: none), whether the history window is on (:func:`history_window`, filled before).
    ``entry = (abase, n_known, n_props, lo)``: the candidates are the ``n_known`` actions at
    ``ap[abase:]`` (the library entry's), then ``n_props`` proposals (``st.gen[i] == 0``:
    digits from ``uniforms[kt, lo:]``; else every action in table order). ``arm = (lengths,
    state, own, p_apose, p_spose, prev_eff)``: the arms, their states, the imitator's own pose
    and the watched arms' previous actions, states (posed) and effects. ``scratch``: see the
    module; the winner lands in ``best_a`` (its pose after: ``best_s``).

    Candidates are compared on the weighted terms only (a zero weight adds exactly ``+0.0``);
    the executed action's three terms are then completed whatever their weights. The terms
    are measured under the imitator's correspondence (``st.cslot[i] >= 0``: its matrix, the
    model's effect mirrored with ``st.creflect[i]``; else App. A's rule, the action term read
    from the action distance table when the model's action has a row, :func:`action_error`);
    with the history window its score is added (:func:`window_error`).

    ``beyond_paper``: ``None`` for a step under the paper's metric (App. A's rule, no history
    window), else ``True``. numba compiles the two apart and drops the branch on it that
    each does not take, so that the paper's steps run without the code of the
    correspondences and of the window.

    Returns:
        ``(best, e, e_action, e_state, e_effect)``: the winner's candidate index and errors.
    """
    i, j, n, m_n, kt, pj = step[0], step[1], step[2], step[3], step[4], step[5]
    if beyond_paper is None:  # the paper's metric
        mapping = (-1, False, st.cw, st.crow, st.cnrows)
        hist = False
    else:
        mapping = mapping_of(st, i)
        hist = step[6]
    # the action term from the table: App. A's rule and the model's action has a row
    first = geo.eoff[st.emb[i]] if pj >= 0 and mapping[0] < 0 else -1
    n_known, n_props = entry[1], entry[2]
    ints, floats, best_a, best_s = scratch[0], scratch[1], scratch[3], scratch[4]
    own, prev_eff = arm[2], arm[5]
    ex0, ey0 = prev_eff[j, 0], prev_eff[j, 1]
    if mapping[1]:
        ey0 = -ey0
    random = st.gen[i] == 0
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
        fill_candidate(c, n, entry, ap, random, uniforms, kt, ints, I_CAND)
        e_a = 0.0
        e_s = 0.0
        e_e = 0.0
        if wa != 0.0:
            e_a = action_error(step, ints, I_CAND, first, mapping, geo, arm, scratch)
        if posed_after:
            pose_after(i, n, ints, I_CAND, geo, arm, scratch, floats, F_SPOSE)
            if ws != 0.0:
                e_s = state_error(step, floats, F_SPOSE, mapping, geo, arm)
            if we != 0.0:
                e_e = effect_error(ex0, ey0, floats, F_SPOSE, n, tip)
        e = wa * e_a + ws * e_s + we * e_e
        score = e
        if hist:  # the window's score too
            score = e + window_error(i, n, m_n, tip, (wa, ws, we, e_s), mapping, geo, arm, scratch)
        if score < best_score:
            best = c
            best_score = score
            best_e = e
            best_ea = e_a
            best_es = e_s
            best_ee = e_e
            for q in range(n):
                best_a[0, q] = ints[I_CAND, q]
            if posed_after:
                for q in range(2 * n):
                    best_s[0, q] = floats[F_SPOSE, q]
    # the executed action's three terms, whatever their weights: those with a weight were
    # computed in the loop, the others are computed now
    if wa == 0.0:
        best_ea = action_error(step, best_a, 0, first, mapping, geo, arm, scratch)
    if not posed_after:
        pose_after(i, n, best_a, 0, geo, arm, scratch, best_s, 0)
    if ws == 0.0:
        best_es = state_error(step, best_s, 0, mapping, geo, arm)
    if we == 0.0:
        best_ee = effect_error(ex0, ey0, best_s, 0, n, tip)
    return best, best_e, best_ea, best_es, best_ee
