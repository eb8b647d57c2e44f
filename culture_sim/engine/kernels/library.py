"""The correspondence library in the compiled engine.

Exact and loose lookup, the key and action pools (reserved, grown and packed between
blocks), and adding keys and actions.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from .geometry import distance_between_poses, effect_distance, grow_rows
from .layout import (
    INITIAL_ACTIONS,
    INITIAL_KEYS,
    K_ABASE,
    K_ACAP,
    K_ACOUNT,
    K_AIDX,
    K_EMB,
    K_NJ,
    POSE_IN_TABLE,
    uncounted,
)


# --- one ALICE step, in four parts -------------------------------------------------------
# A lookup's arguments, grouped as the block kernel holds them (the called ``lookup`` passes
# its arguments word by word, so the tuples hold the arrays it reads and no more):
# ``step = (i, j, n, m_n, explore, pj)``: imitator ``i`` (``n`` joints) watching ``j``
# (``m_n``), whether it explores, ``j``'s action as a row of ``geo.dtab`` (-1: none);
# ``rows = (kb, ke)``: the imitator's keys; ``keys = (ki, kf, ioff, foff)``: the key pools and
# their columns (:class:`.layout.Library`); ``match = (wts, spans, tau, own_span, proprio,
# emb)``: the settings a lookup reads (:class:`.layout.Settings`); ``arm``: the scorer's
# ``(lengths, state, own, p_apose, p_spose, prev_eff)`` (:func:`.scoring.score_candidates`);
# ``seen = (prev_act, prev_state)``: the watched arms' previous actions and states.
@nb.njit(cache=True, inline="always")
def exact_lookup(step, rows, keys, match, arm, seen, geo):
    """Row of the first key in ``kb .. ke - 1`` equal to what model ``j`` did (-1: none).

    Equal on the embodiment and on every weighted component: actions and states joint by
    joint, the effect within ``geo.eff_tol``, and with proprioception the imitator's own
    state.
    """
    i, j, n, m_n = step[0], step[1], step[2], step[3]
    kb, ke = rows
    ki, kf, io, fo = keys
    wts, emb, is_prop = match[0], match[5], match[4][i]
    state, prev_eff = arm[1], arm[5]
    prev_act, prev_state = seen
    wa, ws, we = wts[i, 0], wts[i, 1], wts[i, 2]
    ex, ey = prev_eff[j, 0], prev_eff[j, 1]
    emb_j, eff_tol = emb[j], geo.eff_tol
    o_act, o_st, o_own, o_eff = io[0], io[1], io[2], fo[0]
    for r in range(kb, ke):
        if ki[r, K_EMB] != emb_j:
            continue
        ok = True
        if wa != 0.0:
            for q in range(m_n):
                if ki[r, o_act + q] != prev_act[j, q]:
                    ok = False
                    break
        if ok and ws != 0.0:
            for q in range(m_n):
                if ki[r, o_st + q] != prev_state[j, q]:
                    ok = False
                    break
        if ok and we != 0.0:
            if not effect_distance(kf[r, o_eff], kf[r, o_eff + 1], ex, ey) <= eff_tol:
                ok = False
        if ok and is_prop:
            for q in range(n):
                if ki[r, o_own + q] != state[i, q]:
                    ok = False
                    break
        if ok:
            return r
    return -1


@nb.njit(cache=True, inline="always")
def loose_lookup(step, rows, keys, match, arm, geo):
    """Row of the key in ``kb .. ke - 1`` nearest to what model ``j`` did (-1: none).

    Distances are the weighted metrics normalised by the model's spans; exploring, only
    keys within the looseness ``tau[i]`` count (and with proprioception only keys made in an
    own state within it). Exploiting, the nearest key counts whatever its distance. ``pj``:
    the model's action as a row of ``geo.dtab`` (-1: not tabulated, posed instead); a key's
    action pose is its table row's in ``geo.upose`` if it has one, else its own.
    """
    i, j, n, m_n, explore, pj = step
    kb, ke = rows
    ki, kf, fo = keys[0], keys[1], keys[3]
    wts, spans, tau, own_span, proprio = match[0], match[1], match[2], match[3], match[4]
    own, p_apose, p_spose, prev_eff = arm[2], arm[3], arm[4], arm[5]
    corr_a, corr_b, dtab, upose = geo.corr_a, geo.corr_b, geo.dtab, geo.upose
    wa, ws, we = wts[i, 0], wts[i, 1], wts[i, 2]
    span_a, span_s, span_e = spans[j, 0], spans[j, 1], spans[j, 2]
    th, own_sp, filt = tau[i], own_span[i], proprio[i] and explore
    ex, ey = prev_eff[j, 0], prev_eff[j, 1]
    o_eff, o_apose, o_spose, o_opose = fo[0], fo[1], fo[2], fo[3]
    entry = -1
    best_d = np.inf
    for r in range(kb, ke):
        if filt:
            od = distance_between_poses(own, 0, 0, n, kf, r, o_opose, n, corr_a, corr_b) / own_sp
            if od > th:
                continue
        kn = ki[r, K_NJ]
        d = 0.0
        if wa > 0.0:
            kx = ki[r, K_AIDX]
            if pj >= 0 and kx >= 0:
                pd = dtab[pj, kx]
            else:  # the key's action pose: its table row's if it has one, else its own
                poses, row, col = (upose, kx, 0) if kx >= 0 else (kf, r, o_apose)
                pd = distance_between_poses(p_apose, j, 0, m_n, poses, row, col, kn, corr_a, corr_b)
            d = d + wa * pd / span_a
        if ws > 0.0:
            d = (
                d
                + ws
                * distance_between_poses(p_spose, j, 0, m_n, kf, r, o_spose, kn, corr_a, corr_b)
                / span_s
            )
        if we > 0.0:
            d = d + we * effect_distance(ex, ey, kf[r, o_eff], kf[r, o_eff + 1]) / span_e
        if d < best_d and ((not explore) or d <= th):
            entry = r
            best_d = d
    return entry


@uncounted
def lookup(step, rows, keys, match, arm, seen, geo):
    """Row of imitator ``i``'s key for what model ``j`` did (-1: none), rows ``kb .. ke - 1``.

    The arguments: see above. Exploring with looseness 0, the first equal key
    (:func:`exact_lookup`); otherwise the nearest (:func:`loose_lookup`). One call for both:
    an array passed to the calls of two branches is counted at every step, whichever branch
    runs.
    """
    i, explore = step[0], step[4]
    if explore and match[2][i] == 0.0:
        return exact_lookup(step, rows, keys, match, arm, seen, geo)
    return loose_lookup(step, rows, keys, match, arm, geo)


@nb.njit(cache=True)
def key_room(ki, kf, kbase, kcap, top, cap):
    """The key pools with room for ``cap`` rows at ``top[0]`` (they may have moved).

    A full segment moves to the top doubled and leaves its old rows unused. When the pools
    are full and those rows are at least a quarter of the rows in use, the segments are first
    packed down over them (in pool order, each agent's keys in their order; rows above the
    top are zero, as in fresh pools), so the pools grow with the keys held rather than with
    every segment ever made.
    """
    if top[0] + cap <= min(ki.shape[0], kf.shape[0]):  # (kf is narrower once widened)
        return ki, kf
    pack_keys(ki, kf, kbase, kcap, top)
    return grow_rows(ki, top[0] + cap), grow_rows(kf, top[0] + cap)


@nb.njit(cache=True)
def pack_keys(ki, kf, kbase, kcap, top):
    """Pack the key segments down over the rows moved segments left behind.

    Only when those rows are at least a quarter of the rows in use; in pool order, each
    agent's keys in their order; rows above the top are zero, as in fresh pools.

    Returns:
        Whether it packed.
    """
    held = 0
    for a in range(kcap.shape[0]):
        held += kcap[a]
    if 4 * (top[0] - held) < top[0]:
        return False
    r = 0
    for a in np.argsort(kbase):
        c = kcap[a]
        if c == 0:
            continue
        b = kbase[a]
        if b != r:  # down: r < b, so row by row from the first is safe
            for q in range(c):
                ki[r + q] = ki[b + q]
                kf[r + q] = kf[b + q]
            kbase[a] = r
        r += c
    ki[r : top[0]] = 0
    kf[r : top[0]] = 0
    top[0] = r
    return True


@nb.njit(cache=True)
def pose_columns(kf, fo, rows, width):
    """The float key pool with ``width`` columns more for the action pose (``fo[1]``: the first).

    Made for the first key whose model action has no row of the action distance table (a
    sum of several actions, an action beyond one step a joint, a table outgrown). Rows
    ``0 .. rows - 1`` are copied into a pool of twice as many (at least 64); the keys made
    before keep their table rows' poses, so their new columns stay zero.
    """
    out = np.zeros((max(2 * rows, 64), kf.shape[1] + width))
    out[:rows, : kf.shape[1]] = kf[:rows]
    fo[1] = kf.shape[1]
    return out


@nb.njit(cache=True, inline="always")
def add_key(step, lib, pools, arm, seen, best_a):
    """A new key of agent ``i`` for what model ``j`` did, holding the executed ``best_a``.

    ``step = (i, j, n, m_n, emb_j, pj)``: learner ``i`` (``n`` joints) of model ``j`` (``m_n``
    joints, embodiment ``emb_j``), the model's action as a row of the action distance table
    (``pj``, -1: none; the key then holds the action's pose). ``lib``: the library (its
    ``ki, kf, ap`` may be stale: the pools are ``pools = (ki, kf, ap)``); ``arm`` and ``seen``
    as a lookup's (see above), ``arm``'s state the one the learner chose its action in.

    Returns:
        ``(ki, kf, ap)``: the pools (they may have moved).
    """
    i, j, n, m_n, emb_j, pj = step
    ki, kf, ap = pools
    kbase, kcount, kcap, nact, top = lib.kbase, lib.kcount, lib.kcap, lib.nact, lib.top
    io, fo = lib.ioff, lib.foff
    state, own, p_apose, p_spose, prev_eff = arm[1], arm[2], arm[3], arm[4], arm[5]
    prev_act, prev_state = seen
    o_act, o_st, o_own = io[0], io[1], io[2]
    if kcount[i] == kcap[i]:  # move the key segment, doubled
        cap = max(INITIAL_KEYS, 2 * kcap[i])
        ki, kf = key_room(ki, kf, kbase, kcap, top, cap)
        for r in range(kcount[i]):
            ki[top[0] + r] = ki[kbase[i] + r]
            kf[top[0] + r] = kf[kbase[i] + r]
        kbase[i] = top[0]
        kcap[i] = cap
        top[0] += cap
    if pj < 0 and fo[1] == POSE_IN_TABLE:
        kf = pose_columns(kf, fo, top[0], p_apose.shape[1])
    o_eff, o_apose, o_spose, o_opose = fo[0], fo[1], fo[2], fo[3]
    r = kbase[i] + kcount[i]
    kcount[i] += 1
    ki[r, K_EMB] = emb_j
    ki[r, K_NJ] = m_n
    ki[r, K_AIDX] = pj
    for q in range(m_n):
        if o_act >= 0:
            ki[r, o_act + q] = prev_act[j, q]
        if o_st >= 0:
            ki[r, o_st + q] = prev_state[j, q]
    if o_own >= 0:
        for q in range(n):
            ki[r, o_own + q] = state[i, q]
    if o_eff >= 0:
        kf[r, o_eff] = prev_eff[j, 0]
        kf[r, o_eff + 1] = prev_eff[j, 1]
    for q in range(2 * m_n):
        if o_apose >= 0 and pj < 0:  # (a tabulated action's pose is upose[pj])
            kf[r, o_apose + q] = p_apose[j, q]
        if o_spose >= 0:
            kf[r, o_spose + q] = p_spose[j, q]
    if o_opose >= 0:
        for q in range(2 * n):
            kf[r, o_opose + q] = own[0, q]
    ap = grow_rows(ap, top[1] + INITIAL_ACTIONS)
    ki[r, K_ABASE] = top[1]
    ki[r, K_ACOUNT] = 1
    ki[r, K_ACAP] = INITIAL_ACTIONS
    for q in range(n):
        ap[top[1], q] = best_a[0, q]
    top[1] += INITIAL_ACTIONS
    nact[i] += 1
    return ki, kf, ap


@nb.njit(cache=True, inline="always")
def add_action(i, entry, n, nact, top, ki, ap, best_a):
    """Append the executed ``best_a`` to key ``entry`` of agent ``i`` unless it holds it.

    Returns:
        The action pool (it may have moved).
    """
    n_known = ki[entry, K_ACOUNT]
    abase = ki[entry, K_ABASE]
    for c in range(n_known):
        same = True
        for q in range(n):
            if ap[abase + c, q] != best_a[0, q]:
                same = False
                break
        if same:
            return ap
    if n_known == ki[entry, K_ACAP]:  # move the action segment, doubled
        cap = 2 * ki[entry, K_ACAP]
        ap = grow_rows(ap, top[1] + cap)
        for c in range(n_known):
            ap[top[1] + c] = ap[abase + c]
        ki[entry, K_ABASE] = top[1]
        ki[entry, K_ACAP] = cap
        top[1] += cap
    r = ki[entry, K_ABASE] + n_known
    for q in range(n):
        ap[r, q] = best_a[0, q]
    ki[entry, K_ACOUNT] = n_known + 1
    nact[i] += 1
    return ap
