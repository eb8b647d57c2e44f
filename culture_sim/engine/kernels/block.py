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
@nb.njit(cache=True, inline="always")
def watched_arms(mode, attend):
    """The arms someone imitates (an imitator's model), in agent order."""
    watched = np.zeros(mode.shape[0], np.bool_)
    for i in range(mode.shape[0]):
        if (mode[i] == LEARN or mode[i] == EXPLOIT) and attend[i] >= 0:
            watched[attend[i]] = True
    return np.flatnonzero(watched)


@nb.njit(cache=True, inline="always")
def cross(kt, m, cx, lib, mo, sg):
    """The window boundaries ``cx`` at tick ``kt`` of the block, from entry ``m`` on.

    Each entry's library size is noted (its segment library's when it reads segments) and,
    if asked, its arm restarts outstretched with no history.

    Returns:
        The first entry of a later tick.
    """
    while m < cx.tick.shape[0] and cx.tick[m] == kt:
        i = cx.agent[m]
        if sg is not None and sg.gk[i] > 0:
            cx.keys[m], cx.acts[m] = sg.kcount[i], sg.nact[i]
        else:
            cx.keys[m], cx.acts[m] = lib.kcount[i], lib.nact[i]
        if cx.reset[m]:
            for q in range(mo.state.shape[1]):
                mo.state[i, q] = 0
            mo.hcnt[i] = 0
        m += 1
    return m


@uncounted
def pose_arms(observed, summed, arms, seen, tables, out):
    """A tick's poses: every arm's own and what each watched arm (``observed``) did before.

    ``arms = (lengths, nj, state)``, ``seen = (prev_act, prev_state)``: the arms and what they
    did on the previous tick; ``tables = (cos, sin, eoff, emb, dtab)``: the angle and action
    distance tables (:class:`.layout.Geometry`), the arms' embodiments. ``out = (own_all,
    p_apose, p_spose, pidx)``: every arm's pose, the watched arms' previous action and state
    posed, and that action as a row of ``dtab`` (``pidx``, -1: none). ``summed``: an action
    may be the sum of several (granularity), posed as any digits.
    """
    lengths, nj, state = arms
    prev_act, prev_state = seen
    cos, sin, eoff, emb, dtab = tables
    own_all, p_apose, p_spose, pidx = out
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
def run_block(ticks, uniforms, out, ar, mo, st, lib, geo, sg, cx):
    """Step every agent through ticks ``ticks = (t0, t1)``: ``t0 .. t1 - 1``.

    As ``ReferenceEngine.run``; ``out = (actions, states, tips, errors)``: the block's arrays
    (:class:`.contract.Block`'s), filled in.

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

    Why one long kernel: the tick loop reads each NamedTuple's arrays once, here. What an
    imitator step computes is in called kernels compiled without reference counting
    (:func:`.library.lookup`, :func:`.scoring.score_candidates`, :func:`.scoring.remember`,
    :func:`.segments.segment_decide`), which take the arrays they read in small tuples built
    outside the arms' loop. What remains of the loop writes this kernel's own arrays at every arm's
    step (the scripted action, copy noise, applying the action and noting the learners) or
    at every tick (learning, the commit): cut into kernels inlined here, each array they
    receive is counted up and down at every call (atomic operations at every arm's step);
    cut into called kernels, every call passes its arrays word by word (about 120 ns for
    ~80 arrays); and an earlier cut of the whole loop into inlined kernels made the first
    compile about three times longer (45 s -> 136 s of CPU), numba typing every inlined
    body again at each call site. So the loop stays one function, in the commented steps
    below; only the steps outside an arm's step (the watched arms, once per block; the
    window boundaries, at their ticks) are kernels of their own.
    """
    t0, t1 = ticks
    out_act, out_state, out_tip, out_err = out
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
    nprop, gen, emb, hlen, u_offset = st.nprop, st.gen, st.emb, st.hlen, ar.u_offset
    noise, noise_off = ar.noise, ar.noise_off
    kbase, kcount, nact, top, io, fo = lib.kbase, lib.kcount, lib.nact, lib.top, lib.ioff, lib.foff
    ki, kf, ap = lib.ki, lib.kf, lib.ap
    step, eoff, dtab = geo.step, geo.eoff, geo.dtab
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
    arms, tables = (lengths, nj, state), (cos, sin, eoff, emb, dtab)
    posed = (own_all, p_apose, p_spose, pidx)
    arm = (lengths, state, own, p_apose, p_spose, prev_eff)
    seen = (prev_act, prev_state)
    learned = (lengths, learn_state, own, p_apose, p_spose, prev_eff)  # a learner's arm
    match = (st.wts, st.spans, st.tau, st.own_span, st.proprio, emb)  # a lookup's settings
    keys = (ki, kf, io, fo)  # (made again when the pools move)
    observed = watched_arms(mode, attend)
    c_tick = cx.tick
    n_cross = c_tick.shape[0]
    m = 0

    for kt in range(t1 - t0):
        t = t0 + kt
        if m < n_cross and c_tick[m] == kt:  # window boundaries at this tick
            m = cross(kt, m, cx, lib, mo, sg)
        # every arm's pose, and what each watched arm did on the previous tick, posed once
        # (an arm's action may be the sum of several when an imitator reads segments)
        pose_arms(observed, sg is not None, arms, seen, tables, posed)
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
                    segment_tick(t, i, (uniforms, kt), ar, mo, own, st, geo, sg, best_a)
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
                entry = lookup((i, j, n, m_n, explore, pj), (kb, ke), keys, match, arm, seen, geo)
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
                on = (i, j, n, m_n, kt, pj, hist)
                among = (abase, n_known, n_props, u_offset[i])
                if st.cslot[i] < 0 and not hist:  # the paper's metric: a variant of its own
                    scored = score_candidates(on, among, ap, uniforms, st, geo, arm, scratch, None)
                else:
                    scored = score_candidates(on, among, ap, uniforms, st, geo, arm, scratch, True)
                best, e, e_a, e_s, e_e = scored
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
                    eff = (best_s[0, 2 * (n - 1)] - own_x, best_s[0, 2 * (n - 1) + 1] - own_y)
                    remember((i, j, n, hlen[i], emb[j]), mo, best_a, eff)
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
                who = (i, j, n, nj[j], emb[j], pidx[j])
                ki, kf, ap = add_key(who, lib, (ki, kf, ap), learned, seen, best_a)
            else:  # a key's rows keep their order within the segment when the pools move
                ap = add_action(i, kbase[i] + learn_entry[i], n, nact, top, ki, ap, best_a)
        if n_learn > 0:
            keys = (ki, kf, io, fo)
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
