"""Granularity in the compiled engine.

Segments of model actions answered by sequences of the imitator's own actions (the readable
version is :mod:`culture_sim.alice.segments`).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from ..contract import LEARN
from .geometry import (
    distance_between_poses,
    effect_distance,
    imitator_distance,
    mapping_of,
    pose_any,
    pose_into,
    wrap,
)
from .layout import S_COUNT, S_EMB, S_FIRST, S_FIXED, S_LAST, S_NEXT, S_NJ, S_R, uncounted
from .scoring import history_slot


@nb.njit(cache=True, inline="always")
def segment_error(seg, lengths, state, cand, sg, st, geo, bound):
    """``segments.sequence_error`` of ``cand[:r2]`` against the segment in ``sg``'s scratch.

    ``seg = (i, j, n, m_n, r, r2)``: imitator ``i`` (``n`` joints) answering model ``j``'s
    (``m_n``) segment of ``r`` actions with ``r2`` of its own.

    Also what the history window needs (``segments.sequence_sums``): the candidate's summed
    digits into ``sg.scr_i[7]``, its displacement and the state term at the end.

    Branch and bound: scoring stops once the error so far reaches ``bound`` (the best score
    of the decision so far). That is exact: the weights (``MetricWeights``) and distances are
    >= 0, so adding a term never lowers the rounded sum, the mean divides every candidate's
    sum by the same count, the history terms only add, and a candidate whose score equals
    the best never replaces it.

    Returns:
        ``(stopped, error, error_action, error_state, error_effect, state term at the end,
        dx, dy)``, the error and its three terms means over the aligned points; when
        ``stopped`` the candidate cannot be the best and the rest is not its.
    """
    i, j, n, m_n, r, r2 = seg
    cos, sin = geo.cos, geo.sin
    n_angles = cos.shape[0]
    cur, oacc, csum = sg.scr_i[4], sg.scr_i[6], sg.scr_i[7]
    s_spose, tmp, opose, pm_pose, pm_eff = (
        sg.scr_f[1],
        sg.scr_f[2],
        sg.scr_f[4],
        sg.scr_f[8],
        sg.scr_f[9],
    )
    wa, ws, we = st.wts[i, 0], st.wts[i, 1], st.wts[i, 2]
    mapping, corr_a, corr_b = mapping_of(st, i), geo.corr_a, geo.corr_b
    for q in range(n):
        cur[0, q] = state[i, q]
    pose_into(lengths, i, n, cur, 0, cos, sin, tmp, 0, 0)  # tmp: the posed current state
    tx, ty = tmp[0, 2 * (n - 1)], tmp[0, 2 * (n - 1) + 1]
    tot0, tot1, tot2, tot3 = 0.0, 0.0, 0.0, 0.0
    dxa = 0.0
    dya = 0.0
    es = 0.0
    for q in range(n):
        csum[0, q] = 0
    npts = 1 if sg.gend[i] else r
    u0 = 0
    for p in range(npts):
        v = r if sg.gend[i] else p + 1
        u = r2 if sg.gend[i] else -(-v * r2 // r)
        # the sequence since the last aligned point as one composite action (the model's side
        # is the same for every candidate: model_points)
        for q in range(n):
            oacc[0, q] = 0
        ox = 0.0
        oy = 0.0
        for w in range(u0, u):
            for q in range(n):
                cur[0, q] = wrap(cur[0, q] + cand[w, q], n_angles)
                oacc[0, q] += cand[w, q]
                csum[0, q] += cand[w, q]
            pose_into(lengths, i, n, cur, 0, cos, sin, tmp, 0, 0)
            nx_, ny_ = tmp[0, 2 * (n - 1)], tmp[0, 2 * (n - 1) + 1]
            ox = ox + (nx_ - tx)
            oy = oy + (ny_ - ty)
            dxa = dxa + (nx_ - tx)
            dya = dya + (ny_ - ty)
            tx, ty = nx_, ny_
        pose_any(lengths, i, n, oacc, 0, cos, sin, opose, 0, 0)
        ea = imitator_distance(pm_pose, p, m_n, opose, 0, n, corr_a, corr_b, mapping)
        if (tot0 + wa * ea) / npts >= bound:  # a lower bound of this point's total
            return True, tot0, tot1, tot2, tot3, es, dxa, dya
        ee = effect_distance(pm_eff[p, 0], pm_eff[p, 1], ox, oy)
        es = imitator_distance(s_spose, v - 1, m_n, tmp, 0, n, corr_a, corr_b, mapping)
        tot0 = tot0 + (wa * ea + ws * es + we * ee)
        tot1 = tot1 + ea
        tot2 = tot2 + es
        tot3 = tot3 + ee
        if tot0 / npts >= bound:
            return True, tot0, tot1, tot2, tot3, es, dxa, dya
        u0 = u
    # the last aligned point is the end of both: its state term is the window's
    return False, tot0 / npts, tot1 / npts, tot2 / npts, tot3 / npts, es, dxa, dya


@nb.njit(cache=True, inline="always")
def model_points(seg, lengths, sg, st, geo):
    """The model's side of every aligned point: its composite action posed, its displacement.

    Into ``sg.scr_f[8]`` (row ``p``: the pose of the actions summed since the previous point)
    and ``sg.scr_f[9]`` (row ``p``: their effects summed, y negated under ``mirror``).
    """
    i, j, m_n, r = seg[0], seg[1], seg[3], seg[4]
    s_act, macc, s_eff = sg.scr_i[0], sg.scr_i[5], sg.scr_f[5]
    pm_pose, pm_eff = sg.scr_f[8], sg.scr_f[9]
    npts = 1 if sg.gend[i] else r
    v0 = 0
    for p in range(npts):
        v = r if sg.gend[i] else p + 1
        for q in range(m_n):
            macc[0, q] = 0
        mx = 0.0
        my = 0.0
        for w in range(v0, v):
            for q in range(m_n):
                macc[0, q] += s_act[w, q]
            mx = mx + s_eff[w, 0]
            my = my + s_eff[w, 1]
        pose_any(lengths, j, m_n, macc, 0, geo.cos, geo.sin, pm_pose, p, 0)
        if st.cslot[i] >= 0 and st.creflect[i]:
            my = -my
        pm_eff[p, 0] = mx
        pm_eff[p, 1] = my
        v0 = v


@nb.njit(cache=True, inline="always")
def segment_lookup(seg, explore, state, own, sg, st, geo):
    """``SegmentLibrary.lookup``: the key row matching the segment in scratch (-1: none)."""
    i, j, n, m_n, r = seg[0], seg[1], seg[2], seg[3], seg[4]
    ki, kf, nmax = sg.ki, sg.kf, sg.rec_act.shape[2]
    K = sg.rec_act.shape[1]
    s_act, s_st = sg.scr_i[0], sg.scr_i[1]
    s_apose, s_spose, s_eff = sg.scr_f[0], sg.scr_f[1], sg.scr_f[5]
    wa, ws, we = st.wts[i, 0], st.wts[i, 1], st.wts[i, 2]
    o_st, o_own = S_FIXED + K * nmax, S_FIXED + 2 * K * nmax
    f_apose, f_spose, f_opose = 2 * K, 2 * K + 2 * K * nmax, 2 * K + 4 * K * nmax
    emb_j = st.emb[j]
    row = sg.khead[i]
    if explore and st.tau[i] == 0.0:  # exact: every percept equal, the first such key
        while row >= 0:
            ok = ki[row, S_R] == r and ki[row, S_EMB] == emb_j
            for v in range(r):
                if not ok:
                    break
                for q in range(m_n):
                    if wa != 0.0 and ki[row, S_FIXED + v * nmax + q] != s_act[v, q]:
                        ok = False
                    if ws != 0.0 and ki[row, o_st + v * nmax + q] != s_st[v, q]:
                        ok = False
                if we != 0.0:
                    d = effect_distance(
                        kf[row, 2 * v], kf[row, 2 * v + 1], s_eff[v, 0], s_eff[v, 1]
                    )
                    if not d <= geo.eff_tol:
                        ok = False
                if st.proprio[i]:
                    for q in range(n):
                        if ki[row, o_own + q] != state[i, q]:
                            ok = False
            if ok:
                return row
            row = ki[row, S_NEXT]
        return -1
    th = st.tau[i]
    filt = st.proprio[i] and explore
    entry = -1
    best_d = np.inf
    while row >= 0:
        skip = ki[row, S_R] != r  # segments of different lengths never match
        if filt and not skip:
            od = distance_between_poses(own, 0, 0, n, kf, row, f_opose, n, geo.corr_a, geo.corr_b)
            skip = od / st.own_span[i] > th
        if not skip:
            kn = ki[row, S_NJ]
            tot = 0.0
            for v in range(r):
                d = 0.0
                if wa > 0.0:
                    pd = distance_between_poses(
                        s_apose, v, 0, m_n, kf, row, f_apose + v * 2 * nmax, kn, geo.corr_a,
                        geo.corr_b,
                    )  # fmt: skip
                    d = d + wa * pd / st.spans[j, 0]
                if ws > 0.0:
                    pd = distance_between_poses(
                        s_spose, v, 0, m_n, kf, row, f_spose + v * 2 * nmax, kn, geo.corr_a,
                        geo.corr_b,
                    )  # fmt: skip
                    d = d + ws * pd / st.spans[j, 1]
                if we > 0.0:
                    ed = effect_distance(
                        s_eff[v, 0], s_eff[v, 1], kf[row, 2 * v], kf[row, 2 * v + 1]
                    )
                    d = d + we * ed / st.spans[j, 2]
                tot = tot + d
            d = tot / r
            if d < best_d and ((not explore) or d <= th):
                entry = row
                best_d = d
        row = ki[row, S_NEXT]
    return entry


@nb.njit(cache=True, inline="always")
def add_sequence(sg, seq, r2, nmax):
    """A new row of the sequence pool holding ``seq[:r2]`` (its successor: none)."""
    s = sg.top[1]
    sg.top[1] += 1
    sg.sq[s, 0] = -1
    for u in range(r2):
        for q in range(nmax):
            sg.sq[s, 1 + u * nmax + q] = seq[u, q]
    return s


@nb.njit(cache=True, inline="always")
def segment_learn(seg, entry, best, n_known, state, own, sg, st):
    """Store the chosen sequence: a new key for the segment, or a new sequence of ``entry``."""
    i, j, n, m_n, r, r2 = seg
    ki, kf, sq = sg.ki, sg.kf, sg.sq
    nmax, K = sg.rec_act.shape[2], sg.rec_act.shape[1]
    seq = sg.scr_i[3]
    if entry < 0:
        row = sg.top[0]
        sg.top[0] += 1
        s = add_sequence(sg, seq, r2, nmax)
        ki[row, S_EMB] = st.emb[j]
        ki[row, S_NJ] = m_n
        ki[row, S_R] = r
        ki[row, S_NEXT] = -1
        ki[row, S_FIRST] = s
        ki[row, S_LAST] = s
        ki[row, S_COUNT] = 1
        for v in range(r):
            for q in range(nmax):
                ki[row, S_FIXED + v * nmax + q] = sg.scr_i[0, v, q]
                ki[row, S_FIXED + K * nmax + v * nmax + q] = sg.scr_i[1, v, q]
            for c in range(2):
                kf[row, 2 * v + c] = sg.scr_f[5, v, c]
            for c in range(2 * nmax):
                kf[row, 2 * K + v * 2 * nmax + c] = sg.scr_f[0, v, c]
                kf[row, 2 * K + 2 * K * nmax + v * 2 * nmax + c] = sg.scr_f[1, v, c]
        for q in range(n):
            ki[row, S_FIXED + 2 * K * nmax + q] = state[i, q]
        for c in range(2 * n):
            kf[row, 2 * K + 4 * K * nmax + c] = own[0, c]
        if sg.khead[i] < 0:
            sg.khead[i] = row
        else:
            ki[sg.ktail[i], S_NEXT] = row
        sg.ktail[i] = row
        sg.kcount[i] += 1
        sg.nact[i] += 1
        return
    if best < n_known:
        return
    s = ki[entry, S_FIRST]
    while s >= 0:  # no duplicates
        same = True
        for u in range(r2):
            for q in range(n):
                if sq[s, 1 + u * nmax + q] != seq[u, q]:
                    same = False
        if same:
            return
        s = sq[s, 0]
    s = add_sequence(sg, seq, r2, nmax)
    sq[ki[entry, S_LAST], 0] = s
    ki[entry, S_LAST] = s
    ki[entry, S_COUNT] += 1
    sg.nact[i] += 1


@nb.njit(cache=True, inline="always")
def read_segment(seg, k, lengths, sg, geo):
    """Model ``j``'s last ``k`` actions (oldest first), their first ``r``, into the scratch.

    Actions into ``sg.scr_i[0]``, states after them into ``scr_i[1]``, effects into
    ``scr_f[5]``; the actions and states posed into ``scr_f[0]`` and ``scr_f[1]``.
    """
    j, m_n, r = seg[1], seg[3], seg[4]
    nmax, K = sg.rec_act.shape[2], sg.rec_act.shape[1]
    s_act, s_st = sg.scr_i[0], sg.scr_i[1]
    s_apose, s_spose, s_eff = sg.scr_f[0], sg.scr_f[1], sg.scr_f[5]
    for v in range(r):
        slot = ((sg.head[0] - k + v) % K + K) % K
        for q in range(nmax):
            s_act[v, q] = sg.rec_act[j, slot, q]
            s_st[v, q] = sg.rec_state[j, slot, q]
        s_eff[v, 0] = sg.rec_eff[j, slot, 0]
        s_eff[v, 1] = sg.rec_eff[j, slot, 1]
        pose_any(lengths, j, m_n, s_act, v, geo.cos, geo.sin, s_apose, v, 0)
        pose_any(lengths, j, m_n, s_st, v, geo.cos, geo.sin, s_spose, v, 0)


@nb.njit(cache=True, inline="always")
def segment_window(seg, lengths, mo, st, geo, sg):
    """The history window's sums (``Imitator._segment_window``), one entry per segment.

    The remembered segments' model actions and this segment's summed into ``sg.scr_i[8]``
    (posed into ``scr_f[6]``), the own actions into ``scr_i[9]``; the memory restarts when
    the model's embodiment changed.

    Returns:
        ``(hist, smx, smy, window)``: whether there is a window, this segment's displacement,
        and ``window = (wmx, wmy, wox, woy)`` the window's model (with this segment; y
        negated under ``mirror``) and own displacements.
    """
    i, j, n, m_n, r = seg[0], seg[1], seg[2], seg[3], seg[4]
    s_act, s_eff = sg.scr_i[0], sg.scr_f[5]
    wm, wo, wm_pose = sg.scr_i[8], sg.scr_i[9], sg.scr_f[6]
    hlen = st.hlen[i]
    if hlen > 0 and mo.hcnt[i] > 0 and mo.hemb[i] != st.emb[j]:
        mo.hcnt[i] = 0  # the model's embodiment changed
    hist = hlen > 0 and mo.hcnt[i] > 0
    smx = 0.0  # this segment's displacement
    smy = 0.0
    for q in range(m_n):
        wm[0, q] = 0
    for v in range(r):
        for q in range(m_n):
            wm[0, q] += s_act[v, q]
        smx = smx + s_eff[v, 0]
        smy = smy + s_eff[v, 1]
    wmx, wmy, wox, woy = 0.0, 0.0, 0.0, 0.0
    if hist:
        for q in range(n):
            wo[0, q] = 0
        for h in range(mo.hcnt[i]):
            for q in range(m_n):
                wm[0, q] += mo.hmact[i, h, q]
            for q in range(n):
                wo[0, q] += mo.hoact[i, h, q]
            wmx = wmx + mo.hmeff[i, h, 0]
            wmy = wmy + mo.hmeff[i, h, 1]
            wox = wox + mo.hoeff[i, h, 0]
            woy = woy + mo.hoeff[i, h, 1]
        wmx = wmx + smx
        wmy = wmy + smy
        if st.cslot[i] >= 0 and st.creflect[i]:
            wmy = -wmy
        pose_any(lengths, j, m_n, wm, 0, geo.cos, geo.sin, wm_pose, 0, 0)
    return hist, smx, smy, (wmx, wmy, wox, woy)


@nb.njit(cache=True, inline="always")
def fill_sequence(c, seg, n_known, srow, random, draws, sg):
    """Candidate ``c`` of a decision into ``sg.scr_i[2]``: a known sequence, then proposals.

    The first ``n_known`` follow the entry's list of sequences from row ``srow``; the rest are
    proposals: ``random``, ``r'`` actions from ``draws = (uniforms, kt, lo)``'s
    ``uniforms[kt, lo:]``; else (exhaustive) every sequence, first action most significant.

    Returns:
        The row of the next known sequence.
    """
    n, r2 = seg[2], seg[5]
    cand, nmax = sg.scr_i[2], sg.rec_act.shape[2]
    if c < n_known:
        for u in range(r2):
            for q in range(n):
                cand[u, q] = sg.sq[srow, 1 + u * nmax + q]
        return sg.sq[srow, 0]
    if random:
        uniforms, kt, lo = draws
        base = lo + (c - n_known) * r2 * n
        for u in range(r2):
            for q in range(n):
                cand[u, q] = int(math.floor(uniforms[kt, base + u * n + q] * 3)) - 1
    else:
        code = c - n_known
        for u in range(r2 - 1, -1, -1):
            for q in range(n - 1, -1, -1):
                cand[u, q] = code % 3 - 1
                code //= 3
    return srow


@nb.njit(cache=True, inline="always")
def window_score(seg, lengths, window, ends, st, geo, sg):
    """The history window closed by the candidate (as ``Imitator._segment_window_terms``).

    ``window``: :func:`segment_window`'s; ``ends = (es_end, dxa, dya)``: the candidate's
    state term at the end and displacement (:func:`segment_error`'s), its summed digits in
    ``sg.scr_i[7]``.

    Returns:
        The window's weighted score.
    """
    i, n, m_n = seg[0], seg[2], seg[3]
    wmx, wmy, wox, woy = window
    es_end, dxa, dya = ends
    n_angles = geo.cos.shape[0]
    wo, csum, w_tot = sg.scr_i[9], sg.scr_i[7], sg.scr_i[10]
    wm_pose, wo_pose = sg.scr_f[6], sg.scr_f[7]
    for q in range(n):
        w_tot[0, q] = ((wo[0, q] + csum[0, q]) % n_angles + n_angles) % n_angles
    pose_any(lengths, i, n, w_tot, 0, geo.cos, geo.sin, wo_pose, 0, 0)
    h_a = imitator_distance(
        wm_pose, 0, m_n, wo_pose, 0, n, geo.corr_a, geo.corr_b, mapping_of(st, i)
    )
    h_e = effect_distance(wmx, wmy, wox + dxa, woy + dya)
    return st.wts[i, 0] * h_a + st.wts[i, 1] * es_end + st.wts[i, 2] * h_e


@nb.njit(cache=True, inline="always")
def remember_segment(seg, moves, mo, st, sg):
    """Append this segment and the chosen sequence (``sg.scr_i[3]``) to the history memory.

    ``moves = (smx, smy, bdx, bdy)``: the segment's and the sequence's displacements. The
    oldest entry is dropped when the memory holds ``alice.history`` segments.
    """
    i, j, n, m_n, r, r2 = seg
    smx, smy, bdx, bdy = moves
    nmax = sg.rec_act.shape[2]
    s_act, bseq = sg.scr_i[0], sg.scr_i[3]
    k_ = history_slot(mo, i, st.hlen[i])
    for q in range(nmax):
        mo.hmact[i, k_, q] = 0
        mo.hoact[i, k_, q] = 0
    for v in range(r):
        for q in range(m_n):
            mo.hmact[i, k_, q] += s_act[v, q]
    for u in range(r2):
        for q in range(n):
            mo.hoact[i, k_, q] += bseq[u, q]
    mo.hmeff[i, k_, 0] = smx
    mo.hmeff[i, k_, 1] = smy
    mo.hoeff[i, k_, 0] = bdx
    mo.hoeff[i, k_, 1] = bdy
    mo.hcnt[i] = k_ + 1
    mo.hemb[i] = st.emb[j]


@nb.njit(cache=True, inline="always")
def store_plan(seg, errs, sg):
    """The chosen sequence (``sg.scr_i[3]``) as imitator ``i``'s plan, with its errors.

    ``errs = (e, e_action, e_state, e_effect)``, recorded at every tick of the segment.
    """
    i, r, r2 = seg[0], seg[4], seg[5]
    bseq = sg.scr_i[3]
    for u in range(r2):
        for q in range(sg.rec_act.shape[2]):
            sg.plan[i, u, q] = bseq[u, q]
    sg.pmeta[i, 0] = r
    sg.pmeta[i, 1] = r2
    sg.pmeta[i, 2] = 0
    sg.pmeta[i, 3] = 1
    for q in range(4):
        sg.perr[i, q] = errs[q]


@uncounted
def segment_decide(i, r, explore, draws, ar, mo, own, st, geo, sg):
    """``ReferenceEngine._imitate_segment``'s decision: read, look up, score, learn, plan.

    The segment is model ``j = ar.attend[i]``'s last ``k`` actions (oldest first), its first
    ``r`` (:func:`read_segment`); the candidates are the entry's sequences then the proposals
    (:func:`fill_sequence`, ``draws = (uniforms, kt)``: the block's uniforms and the tick's
    row). With ``alice.history`` the window over the last ``h`` segments
    (``Imitator._segment_window``, the memory in ``mo``'s history arrays, one entry per
    segment) adds its score (:func:`segment_window`, :func:`window_score`).

    A called kernel compiled without reference counting (:data:`.layout.uncounted`), as the
    scorer of single actions: it allocates nothing, and the steps inlined into it pass the
    named tuples at no cost.
    """
    j, lengths = ar.attend[i], ar.lengths
    n, m_n = ar.nj[i], ar.nj[j]
    nmax = sg.rec_act.shape[2]
    k, k2 = sg.gk[i], sg.gk2[i]
    r2 = -(-r * k2 // k)
    seg = (i, j, n, m_n, r, r2)
    cand, bseq = sg.scr_i[2], sg.scr_i[3]
    read_segment(seg, k, lengths, sg, geo)
    hist, smx, smy, window = segment_window(seg, lengths, mo, st, geo, sg)
    model_points(seg, lengths, sg, st, geo)
    entry = segment_lookup(seg, explore, mo.state, own, sg, st, geo)
    n_known = 0
    srow = -1
    if entry >= 0:
        n_known = sg.ki[entry, S_COUNT]
        srow = sg.ki[entry, S_FIRST]
    n_props = 0
    if explore or n_known == 0:
        n_props = st.nprop[i] if st.gen[i] == 0 else 3 ** (n * r2)
    random = st.gen[i] == 0
    cands = (draws[0], draws[1], ar.u_offset[i])
    best = -1
    best_score = np.inf
    errs = (np.inf, 0.0, 0.0, 0.0)
    bdx, bdy = 0.0, 0.0
    for c in range(n_known + n_props):
        srow = fill_sequence(c, seg, n_known, srow, random, cands, sg)
        stopped, e, e_a, e_s, e_e, es_end, dxa, dya = segment_error(
            seg, lengths, mo.state, cand, sg, st, geo, best_score
        )
        if stopped:  # its error alone reaches the best score: it cannot win
            continue
        score = e
        if hist:
            score = e + window_score(seg, lengths, window, (es_end, dxa, dya), st, geo, sg)
        if score < best_score:
            best = c
            best_score = score
            errs = (e, e_a, e_s, e_e)
            bdx, bdy = dxa, dya
            for u in range(r2):
                for q in range(nmax):
                    bseq[u, q] = cand[u, q] if q < n else 0
    if explore:
        segment_learn(seg, entry, best, n_known, mo.state, own, sg, st)
    if st.hlen[i] > 0:  # remember this segment and the chosen sequence
        remember_segment(seg, (smx, smy, bdx, bdy), mo, st, sg)
    store_plan(seg, errs, sg)


@nb.njit(cache=True, inline="always")
def segment_tick(t, i, draws, ar, mo, own, st, geo, sg, best_a):
    """One tick of a segmenting imitator: decide at a segment's start, then play the plan.

    ``draws = (uniforms, kt)``: the block's uniforms and the tick's row. Writes this tick's
    share of the sequence, summed, into ``best_a`` (zeros when the plan is played out).
    """
    T = sg.tpe[0]
    k = sg.gk[i]
    tau = ((t - ar.start[i]) % T + T) % T
    if tau % k == 0 or sg.pmeta[i, 3] == 0:
        r = k if k < T - tau else T - tau
        segment_decide(i, r, ar.mode[i] == LEARN, draws, ar, mo, own, st, geo, sg)
    r, r2, v = sg.pmeta[i, 0], sg.pmeta[i, 1], sg.pmeta[i, 2]
    for q in range(best_a.shape[1]):
        best_a[0, q] = 0
    if v < r:
        for u in range(-(-v * r2 // r), -(-(v + 1) * r2 // r)):
            for q in range(ar.nj[i]):
                best_a[0, q] += sg.plan[i, u, q]
        sg.pmeta[i, 2] = v + 1


@nb.njit(cache=True)
def repose_segment_keys(lengths, i, n, sg, cos, sin):
    """Pose the own states of agent ``i``'s segment keys with its current lengths."""
    nmax, K = sg.rec_act.shape[2], sg.rec_act.shape[1]
    o_own, f_opose = S_FIXED + 2 * K * nmax, 2 * K + 4 * K * nmax
    row = sg.khead[i]
    while row >= 0:
        pose_any(lengths, i, n, sg.ki[row : row + 1, o_own:], 0, cos, sin, sg.kf, row, f_opose)
        row = sg.ki[row, S_NEXT]
