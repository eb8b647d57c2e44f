"""Libraries that start knowing a behaviour (``Imitator.learn_known``), in the compiled engine.

Each learner is taken to have watched a model of its own embodiment perform its behaviour
from the outstretched state and to have stored its own action (or, with a granularity, its own
actions of each segment) for every percept, under its own matching. The model's percept
material lives in row ``i`` of the arrays the lookups read as model ``j``, with ``j = i``:
the model's embodiment is the learner's, so its lengths, embodiment id and spans are the
learner's own.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from .geometry import pose_any, pose_into, unit_code, wrap
from .layout import S_COUNT
from .library import add_action, add_key, lookup
from .segments import segment_learn, segment_lookup


@nb.njit(cache=True)
def learn_known(which, acts, lengths, nj, st, lib, geo):
    """Single actions: every learner of ``which`` learns ``acts[k]`` (units of the step).

    ``acts``: ``(len(which), T, nmax)``. Returns the key and action pools ``(ki, kf, ap)``
    (they may have moved).
    """
    n_agents, nmax = lengths.shape
    ki, kf, ap = lib.ki, lib.kf, lib.ap
    prev_act = np.zeros((n_agents, nmax), np.int64)
    prev_state = np.zeros((n_agents, nmax), np.int64)
    prev_eff = np.zeros((n_agents, 2))
    p_apose = np.zeros((n_agents, 2 * nmax))
    p_spose = np.zeros((n_agents, 2 * nmax))
    state = np.zeros((n_agents, nmax), np.int64)
    own = np.zeros((1, 2 * nmax))
    best_a = np.zeros((1, nmax), np.int64)
    # the learner's arm and what it watches, as a lookup reads them (library.py)
    arm = (lengths, state, own, p_apose, p_spose, prev_eff)
    work = (arm, (prev_act, prev_state), best_a)
    for k in range(which.shape[0]):
        i = which[k]
        n = nj[i]
        held = -1
        while held != lib.kcount[i] + lib.nact[i]:  # watched until it changes nothing
            held = lib.kcount[i] + lib.nact[i]
            for q in range(nmax):
                state[i, q] = 0
            ki, kf, ap = _watch_once(i, k, n, acts, st, lib, geo, (ki, kf, ap), work)
    return ki, kf, ap


@nb.njit(cache=True)
def _watch_once(i, k, n, acts, st, lib, geo, pools, work):
    """One watching of ``acts[k]`` by learner ``i`` (see :func:`learn_known`).

    ``pools = (ki, kf, ap)``: the library's pools (returned, they may move); ``work = (arm,
    seen, best_a)``: the learner's arm, what it watches and its action (:func:`learn_known`).
    """
    ki, kf, ap = pools
    arm, seen, best_a = work
    lengths, state, own, p_apose, p_spose, prev_eff = arm
    prev_act, prev_state = seen
    cos, sin = geo.cos, geo.sin
    n_angles = cos.shape[0]
    match = (st.wts, st.spans, st.tau, st.own_span, st.proprio, st.emb)
    for t in range(acts.shape[1]):
        for q in range(n):
            prev_act[i, q] = acts[k, t, q]
            prev_state[i, q] = wrap(state[i, q] + acts[k, t, q], n_angles)
            best_a[0, q] = acts[k, t, q]
        pose_into(lengths, i, n, state, i, cos, sin, own, 0, 0)
        pose_into(lengths, i, n, prev_act, i, cos, sin, p_apose, i, 0)
        pose_into(lengths, i, n, prev_state, i, cos, sin, p_spose, i, 0)
        prev_eff[i, 0] = p_spose[i, 2 * (n - 1)] - own[0, 2 * (n - 1)]
        prev_eff[i, 1] = p_spose[i, 2 * (n - 1) + 1] - own[0, 2 * (n - 1) + 1]
        pj = -1
        if geo.dtab.shape[0] > 0:
            c = unit_code(prev_act, i, n)
            pj = geo.eoff[st.emb[i]] + c if c >= 0 else -1
        kb = lib.kbase[i]
        # exploring, as a typed bool (a literal True would compile a second lookup)
        keys = (ki, kf, lib.ioff, lib.foff)
        step = (i, i, n, n, np.bool_(True), pj)
        entry = lookup(step, (kb, kb + lib.kcount[i]), keys, match, arm, seen, geo)
        if entry < 0:
            ki, kf, ap = add_key((i, i, n, n, st.emb[i], pj), lib, (ki, kf, ap), arm, seen, best_a)
        else:
            ap = add_action(i, entry, n, lib.nact, lib.top, ki, ap, best_a)
        for q in range(n):
            state[i, q] = prev_state[i, q]
    return ki, kf, ap


@nb.njit(cache=True)
def learn_known_segments(which, acts, lengths, nj, st, geo, sg):
    """Granularity (``model == imitator``): each segment answered by its own actions.

    The segments are cut from the behaviour's start, ``sg.gk[i]`` actions each (the last one
    shorter); the pools of ``sg`` must have a row for each.
    """
    n_agents, nmax = lengths.shape
    state = np.zeros((n_agents, nmax), np.int64)
    own = np.zeros((1, 2 * nmax))
    tip = np.zeros((1, 2 * nmax))
    work = (state, own, tip)
    for k in range(which.shape[0]):
        i = which[k]
        held = -1
        while held != sg.kcount[i] + sg.nact[i]:  # watched until it changes nothing
            held = sg.kcount[i] + sg.nact[i]
            for q in range(nmax):
                state[i, q] = 0
            _watch_segments_once(i, k, nj[i], acts, lengths, st, geo, sg, work)


@nb.njit(cache=True)
def _watch_segments_once(i, k, n, acts, lengths, st, geo, sg, work):
    """One watching of ``acts[k]`` by segmenting learner ``i`` (:func:`learn_known_segments`).

    ``work = (state, own, tip)``: the learner's state, its pose, the tip before an action.
    """
    state, own, tip = work
    nmax = lengths.shape[1]
    cos, sin = geo.cos, geo.sin
    n_angles = cos.shape[0]
    s_act, s_st, seq = sg.scr_i[0], sg.scr_i[1], sg.scr_i[3]
    s_apose, s_spose, s_eff = sg.scr_f[0], sg.scr_f[1], sg.scr_f[5]
    T = acts.shape[1]
    g = sg.gk[i]
    for s0 in range(0, T, g):
        r = g if g < T - s0 else T - s0
        pose_into(lengths, i, n, state, i, cos, sin, own, 0, 0)
        for v in range(r):
            for q in range(nmax):  # (whole scratch rows: zeros past the arm's joints)
                before = s_st[v - 1, q] if v > 0 else state[i, q]
                s_act[v, q] = acts[k, s0 + v, q] if q < n else 0
                s_st[v, q] = wrap(before + s_act[v, q], n_angles) if q < n else 0
                seq[v, q] = s_act[v, q]
            pose_any(lengths, i, n, s_act, v, cos, sin, s_apose, v, 0)
            pose_any(lengths, i, n, s_st, v, cos, sin, s_spose, v, 0)
            if v == 0:
                pose_into(lengths, i, n, state, i, cos, sin, tip, 0, 0)
            else:
                pose_any(lengths, i, n, s_st, v - 1, cos, sin, tip, 0, 0)
            s_eff[v, 0] = s_spose[v, 2 * (n - 1)] - tip[0, 2 * (n - 1)]
            s_eff[v, 1] = s_spose[v, 2 * (n - 1) + 1] - tip[0, 2 * (n - 1) + 1]
        seg = (i, i, n, n, r, r)
        entry = segment_lookup(seg, True, state, own, sg, st, geo)
        n_known = sg.ki[entry, S_COUNT] if entry >= 0 else 0
        segment_learn(seg, entry, n_known, n_known, state, own, sg, st)
        for q in range(n):
            state[i, q] = s_st[r - 1, q]
