"""The block kernel: every arm of a model stepped through a block of ticks.

Also the fold of a block into the model's open windows.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from ..contract import (
    EXPLOIT,
    IDLE,
    LEARN,
    SCRIPTED,
)
from .geometry import pose_any, pose_into, unit_code, wrap
from .layout import K_ABASE, K_ACOUNT, uncounted
from .library import add_action, add_key, lookup
from .scoring import history_window, remember, score_candidates
from .segments import segment_tick


# --- the block kernel ---------------------------------------------------------------------
@uncounted
def pose_arms(
    lengths, nj, state, own_all, observed, prev_act, prev_state, summed, cos, sin, geo_rows
):
    """A tick's poses: every arm's own (``own_all``) and what each watched arm did before.

    ``geo_rows = (p_apose, p_spose, eoff, emb, dtab, pidx)``: the watched arms' previous
    action and state posed, and that action as a row of ``dtab`` (``pidx``, -1: none).
    ``summed``: an action may be the sum of several (granularity), posed as any digits.
    """
    p_apose, p_spose, eoff, emb, dtab, pidx = geo_rows
    for i in range(nj.shape[0]):
        pose_into(lengths, i, nj[i], state, i, cos, sin, own_all, i, 0)
    for jj in range(observed.shape[0]):
        j = observed[jj]
        if summed:
            pose_any(lengths, j, nj[j], prev_act, j, cos, sin, p_apose, j, 0)
        else:
            pose_into(lengths, j, nj[j], prev_act, j, cos, sin, p_apose, j, 0)
        pose_into(lengths, j, nj[j], prev_state, j, cos, sin, p_spose, j, 0)
        if dtab.shape[0] > 0:
            c = unit_code(prev_act, j, nj[j])
            pidx[j] = eoff[emb[j]] + c if c >= 0 else -1


@nb.njit(cache=True)
def run_block(t0, t1, uniforms, out_act, out_state, out_tip, out_err, ar, mo, st, lib, geo, sg, cx):
    """Step every agent through ticks ``t0 .. t1 - 1`` (see ``ReferenceEngine.run``).

    ``cx``: the window boundaries inside the block (:class:`Crossings`, possibly empty):
    before its tick, an entry's library size is noted and, if asked, its arm restarts
    outstretched (``FastEngine.reset``), as the model would between two blocks.

    ``sg``: the granularity state (:class:`Segments`), or ``None`` when every imitator reads
    single actions; numba then compiles this kernel without any of the granularity code (the
    ``sg is None`` branches are pruned), so the default path pays nothing for it.

    Returns:
        ``(ki, kf, ap)``: the library's pools (they may have moved; the rest of the library
        is changed in place). Three arrays, not the library: each array returned is boxed
        into a new Python object at every call.

    Why one long kernel: the tick loop reads each NamedTuple's arrays once, here, and the
    kernels it calls per imitator step (lookup, scoring, learning) are inlined into it. Cut
    into called kernels, every call passes the ~80 arrays they read (about 120 ns a call, a
    few tenths of a microsecond per imitator step, up to 1.5x on proprioceptive keys); cut
    into inlined kernels, numba types every inlined body again at each call site, which
    made the first compile about three times longer (45 s -> 136 s of CPU). So the loop
    stays one function, in the commented steps below.
    """
    n_agents = ar.nj.shape[0]
    nmax = mo.state.shape[1]
    n_angles = geo.cos.shape[0]
    # the named tuples' fields, read once (each read of a tuple field counts a reference)
    lengths, nj, mode, attend, cos, sin = ar.lengths, ar.nj, ar.mode, ar.attend, geo.cos, geo.sin
    start, script_base, script_len, script_pool = (
        ar.start,
        ar.script_base,
        ar.script_len,
        ar.script_pool,
    )
    state, prev_act, prev_state, prev_eff = mo.state, mo.prev_act, mo.prev_state, mo.prev_eff
    wts, tau, proprio, nprop, gen = st.wts, st.tau, st.proprio, st.nprop, st.gen
    own_span, spans, emb, u_offset = st.own_span, st.spans, st.emb, ar.u_offset
    noise, noise_off = ar.noise, ar.noise_off
    kbase, kcount, kcap, nact, top, io, fo = (
        lib.kbase,
        lib.kcount,
        lib.kcap,
        lib.nact,
        lib.top,
        lib.ioff,
        lib.foff,
    )
    ki, kf, ap = lib.ki, lib.kf, lib.ap
    step, eff_tol, corr_a, corr_b = geo.step, geo.eff_tol, geo.corr_a, geo.corr_b
    eoff, dtab, upose = geo.eoff, geo.dtab, geo.upose
    hlen = st.hlen
    p_apose = np.zeros((n_agents, 2 * nmax))
    p_spose = np.zeros((n_agents, 2 * nmax))
    own = np.zeros((1, 2 * nmax))
    best_a = np.zeros((1, nmax), np.int64)
    best_s = np.zeros((1, 2 * nmax))
    after_p = np.zeros((1, 2 * nmax))
    scratch = (np.zeros((5, nmax), np.int64), np.zeros((4, 2 * nmax)), np.zeros(4), best_a, best_s)
    new_act = np.zeros((n_agents, nmax), np.int64)
    new_eff = np.zeros((n_agents, 2))
    pidx = np.full(n_agents, -1, np.int64)  # each watched arm's action as a row of dtab
    own_all = np.zeros((n_agents, 2 * nmax))
    # this tick's learners, in agent order: the key's place (-1: a new key), the executed
    # action before noise and the own state it was chosen in
    learners = np.zeros(n_agents, np.int64)
    n_learn = 0
    learn_entry = np.zeros(n_agents, np.int64)
    learn_act = np.zeros((n_agents, nmax), np.int64)
    learn_state = np.zeros((n_agents, nmax), np.int64)
    geo_rows = (p_apose, p_spose, eoff, emb, dtab, pidx)
    arm = (lengths, state, own, p_apose, p_spose, prev_eff)
    # the arms someone imitates in this block
    watched = np.zeros(n_agents, np.bool_)
    for i in range(n_agents):
        if (mode[i] == LEARN or mode[i] == EXPLOIT) and attend[i] >= 0:
            watched[attend[i]] = True
    observed = np.flatnonzero(watched)
    c_tick, c_agent, c_reset = cx.tick, cx.agent, cx.reset
    n_cross = c_tick.shape[0]
    m = 0

    for kt in range(t1 - t0):
        t = t0 + kt
        while m < n_cross and c_tick[m] == kt:  # window boundaries at this tick
            i = c_agent[m]
            if sg is not None and sg.gk[i] > 0:
                cx.keys[m], cx.acts[m] = sg.kcount[i], sg.nact[i]
            else:
                cx.keys[m], cx.acts[m] = kcount[i], nact[i]
            if c_reset[m]:
                for q in range(nmax):
                    state[i, q] = 0
                mo.hcnt[i] = 0
            m += 1
        # every arm's pose, and what each watched arm did on the previous tick, posed once
        # (an arm's action may be the sum of several when an imitator reads segments)
        pose_arms(
            lengths, nj, state, own_all, observed, prev_act, prev_state, sg is not None, cos,
            sin, geo_rows,
        )  # fmt: skip
        for i in range(n_agents):
            n = nj[i]
            md = mode[i]
            for q in range(2 * n):
                own[0, q] = own_all[i, q]
            own_x = own[0, 2 * (n - 1)]
            own_y = own[0, 2 * (n - 1) + 1]
            have_tip = False  # an imitator's new pose is its executed action's best_s
            segmenting = False  # (constant in the kernel compiled for sg None)
            if sg is not None:
                segmenting = sg.gk[i] > 0
            if md == IDLE or md == SCRIPTED:
                for q in range(4):
                    out_err[kt, i, q] = np.nan
            if md == IDLE:
                for q in range(nmax):
                    best_a[0, q] = 0
            elif md == SCRIPTED:
                length = script_len[i]
                s = ((t - start[i]) % length + length) % length
                r = script_base[i] + s
                for q in range(nmax):
                    best_a[0, q] = script_pool[r, q] if q < n else 0
            elif segmenting:  # granularity: a tick of the imitator's planned sequence
                if sg is not None:  # always here; the test lets numba prune this for sg None
                    explore = md == LEARN
                    segment_tick(t, kt, i, explore, uniforms, ar, mo, own, st, geo, sg, best_a)
                    for q in range(4):
                        out_err[kt, i, q] = sg.perr[i, q]
                    # copy noise, as below
                    if noise[i] > 0.0:
                        lo = noise_off[i]
                        if uniforms[kt, lo] < noise[i]:
                            q = int(math.floor(uniforms[kt, lo + 1] * n))
                            best_a[0, q] = int(math.floor(uniforms[kt, lo + 2] * 3)) - 1
            else:
                explore = md == LEARN
                j = attend[i]
                m_n = nj[j]
                kb, ke = kbase[i], kbase[i] + kcount[i]
                pj = pidx[j]
                # 1. lookup
                entry = lookup(
                    i, j, n, m_n, explore, kb, ke, ki, kf, io, fo, wts, spans, tau, own_span,
                    proprio, emb, own, state, prev_act, prev_state, prev_eff, p_apose, p_spose,
                    eff_tol, corr_a, corr_b, pj, dtab, upose,
                )  # fmt: skip
                # 2. candidates: the entry's actions, then the proposals
                n_known = 0
                abase = 0
                if entry >= 0:
                    n_known = ki[entry, K_ACOUNT]
                    abase = ki[entry, K_ABASE]
                n_props = 0
                if explore or n_known == 0:
                    n_props = nprop[i] if gen[i] == 0 else 3**n
                # 3. scoring (under the imitator's correspondence, with its history window)
                hist = hlen[i] > 0 and history_window(
                    i, j, n, m_n, lengths, mo, geo, emb[j], scratch
                )
                best, e, e_a, e_s, e_e = score_candidates(
                    (i, j, n, m_n, kt, pj, hist), (abase, n_known, n_props, u_offset[i]), ap,
                    uniforms, st, geo, arm, scratch,
                )  # fmt: skip
                out_err[kt, i, 0] = e
                out_err[kt, i, 1] = e_a
                out_err[kt, i, 2] = e_s
                out_err[kt, i, 3] = e_e
                have_tip = True
                # 4. learn: noted here, done once every arm has stepped (see below)
                if explore and (entry < 0 or best >= n_known):
                    learners[n_learn] = i
                    n_learn += 1
                    learn_entry[i] = entry - kb if entry >= 0 else -1
                    for q in range(n):
                        learn_act[i, q] = best_a[0, q]
                        learn_state[i, q] = state[i, q]
                if hlen[i] > 0:  # remember the chosen action (as Imitator.step: before noise)
                    remember(
                        i, j, n, nmax, mo, prev_act, prev_eff, best_a,
                        best_s[0, 2 * (n - 1)] - own_x, best_s[0, 2 * (n - 1) + 1] - own_y,
                        hlen[i], emb[j],
                    )  # fmt: skip
                # 5. copy noise: what the arm does, not what it learned (contract.perturb,
                # the same operations)
                if noise[i] > 0.0:
                    lo = noise_off[i]
                    if uniforms[kt, lo] < noise[i]:
                        q = int(math.floor(uniforms[kt, lo + 1] * n))
                        best_a[0, q] = int(math.floor(uniforms[kt, lo + 2] * 3)) - 1
                        have_tip = False
            # apply the action
            if sg is None:
                for q in range(n):
                    state[i, q] = wrap(state[i, q] + best_a[0, q], n_angles)
            else:  # possibly a sum of several actions
                for q in range(n):
                    state[i, q] = ((state[i, q] + best_a[0, q]) % n_angles + n_angles) % n_angles
            if have_tip:
                tx = best_s[0, 2 * (n - 1)]
                ty = best_s[0, 2 * (n - 1) + 1]
            else:
                pose_into(lengths, i, n, state, i, cos, sin, after_p, 0, 0)
                tx = after_p[0, 2 * (n - 1)]
                ty = after_p[0, 2 * (n - 1) + 1]
            new_eff[i, 0] = tx - own_x
            new_eff[i, 1] = ty - own_y
            out_tip[kt, i, 0] = tx
            out_tip[kt, i, 1] = ty
            for q in range(nmax):
                if q < n:
                    new_act[i, q] = best_a[0, q]
                    out_act[kt, i, q] = best_a[0, q] * step
                    out_state[kt, i, q] = state[i, q] * step
                else:
                    new_act[i, q] = 0
                    out_act[kt, i, q] = 0
                    out_state[kt, i, q] = 0
        # 4. learn, in agent order, with what each learner saw and did (the pools a new key
        # may move are not reassigned in the loop above: a moved array there is counted up
        # and down at every arm's step)
        for k in range(n_learn):
            i = learners[k]
            j = attend[i]
            n = nj[i]
            for q in range(2 * n):
                own[0, q] = own_all[i, q]
            for q in range(n):
                best_a[0, q] = learn_act[i, q]
            if learn_entry[i] < 0:
                ki, kf, ap = add_key(
                    i, j, n, nj[j], emb[j], kbase, kcount, kcap, nact, top, io, fo, ki, kf, ap,
                    prev_act, prev_state, prev_eff, learn_state, p_apose, p_spose, own, best_a,
                    pidx[j],
                )  # fmt: skip
            else:  # a key's rows keep their order within the segment when the pools move
                ap = add_action(i, kbase[i] + learn_entry[i], n, nact, top, ki, ap, best_a)
        n_learn = 0
        # commit: everyone perceives this tick's results on the next one
        for i in range(n_agents):
            for q in range(nmax):
                prev_act[i, q] = new_act[i, q]
                prev_state[i, q] = state[i, q]
            prev_eff[i, 0] = new_eff[i, 0]
            prev_eff[i, 1] = new_eff[i, 1]
        if sg is not None:  # every arm's last actions, for the imitators reading segments
            h = sg.head[0]
            for i in range(n_agents):
                for q in range(nmax):
                    sg.rec_act[i, h, q] = new_act[i, q]
                    sg.rec_state[i, h, q] = state[i, q]
                sg.rec_eff[i, h, 0] = new_eff[i, 0]
                sg.rec_eff[i, h, 1] = new_eff[i, 1]
            sg.head[0] = (h + 1) % sg.rec_act.shape[1]
    return ki, kf, ap


@nb.njit(cache=True)
def fold_block(t0, T, step, actions, errors, last_actions, rec, open_w, closed, codes):
    """The model's per-block bookkeeping (``CultureModel._record``) in one call.

    The block's ``actions`` and ``errors`` (:class:`.contract.Block`'s) folded into the
    open windows ``open_w`` (:class:`.layout.Windows` of ``T`` ticks) of the recording
    agents ``rec`` (:class:`.layout.Recorders`), the windows that end inside the block
    copied out into ``closed`` (:func:`fold_windows`); ``codes`` receives the imitators'
    action codes (:func:`action_codes`).

    Returns:
        The number of windows copied out.
    """
    w = fold_windows(t0, T, actions, errors, last_actions, rec, open_w, closed)
    action_codes(actions, rec.imitators, step, codes)
    return w


@nb.njit(cache=True)
def fold_windows(t0, T, actions, errors, last_actions, rec, open_w, closed):
    """Each recording agent's live ticks (inside one of its windows) into its open window.

    The executed action into ``beh[i, offset]``, the model's previous action (the tick
    before ``t0``: ``last_actions``) into ``seen[i, offset]`` and the tick's errors (NaN as
    0) added to ``err[i]`` tick by tick. A window that ends inside the block (its boundary
    performed by the kernel, see :class:`.layout.Crossings`) is copied out, in closing order
    (by tick, then agent), into the next rows of ``closed``, and the next window's sums start
    at 0.

    Returns:
        The number of windows copied out.
    """
    beh, seen, err = open_w.beh, open_w.seen, open_w.err
    b, nmax = actions.shape[0], actions.shape[2]
    w = 0
    for k in range(b):
        for a in range(rec.active.shape[0]):
            i = rec.active[a]
            d = t0 + k - rec.start[i]
            if d < 0 or d // T >= rec.windows[i]:
                continue
            j = rec.attend[i]
            if j < 0:
                j = 0
            off = d % T
            if off == 0 and k > 0:  # a window opened inside the block
                for q in range(4):
                    err[i, q] = 0.0
            for q in range(nmax):
                beh[i, off, q] = actions[k, i, q]
                seen[i, off, q] = last_actions[j, q] if k == 0 else actions[k - 1, j, q]
            for q in range(4):
                e = errors[k, i, q]
                if not np.isnan(e):
                    err[i, q] += e
            if off == T - 1 and k < b - 1:  # the window closes inside the block
                closed.beh[w] = beh[i]
                closed.seen[w] = seen[i]
                for q in range(4):
                    closed.err[w, q] = err[i, q]
                w += 1
    return w


@nb.njit(cache=True)
def action_codes(actions, imitators, step, codes):
    """``codes[k, a]``: imitator ``imitators[a]``'s action at tick ``k`` as a code.

    As ``measures.action_codes``: digit ``d_q + 1`` of each joint's step ``d_q``, first joint
    least significant.
    """
    for k in range(actions.shape[0]):
        for a in range(imitators.shape[0]):
            i = imitators[a]
            c = 0
            wq = 1
            for q in range(actions.shape[2]):
                c += (actions[k, i, q] // step + 1) * wq
                wq *= 3
            codes[k, a] = c
