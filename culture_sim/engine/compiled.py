"""The compiled engine: every arm of a model stepped by one numba kernel per block of ticks.

:class:`FastEngine` has the interface of :class:`culture_sim.engine.reference.ReferenceEngine` and
produces the same numbers bit for bit: it does the same floating-point operations in the same
order (poses through the step's cosine/sine table, explicit ``sqrt(dx*dx + dy*dy)``, sums in
joint order, means as ``sum / n``, strict ``<`` in every argmin). What differs is the layout:

- **Struct of arrays.** Arm state, the previous tick's percept material, settings and library
  bookkeeping are arrays indexed by agent; no Python object is touched per tick.
- **Keys with their poses.** A key row holds the model's action pose, state pose and effect (and
  the imitator's own pose with proprioception) as computed when the key was made, so loose
  lookup is a scan of contiguous floats. Only the components some imitator's weights use are
  stored (column offsets are fixed per model, but for the action pose's: see the next point).
  A key whose model action has a row of the action distance table holds no action pose: the
  table's poses (``Geometry.upose``) are the same numbers, held once per unit action.
- **Per-agent growable segments.** Each agent's keys occupy a contiguous segment of one shared
  pool, and each key's actions a segment of the action pool; a full segment moves to the end of
  its pool with doubled capacity (the pools themselves double when needed, inside the kernel).
- **One percept per model per tick.** The poses of what an arm did are computed once per tick,
  however many imitators watch it.
- **Action terms from a table.** The distance between two unit actions depends only on the
  two embodiments and the two actions, so it is computed once per pair (:class:`Geometry`)
  and looked up by the loose lookup and the scorer.
- **No reference counting in the inner loops.** The lookups and scorers are compiled without
  numba's reference counts (:data:`_uncounted`).
- **Only the weighted terms in the argmin.** A term with weight 0 adds exactly ``+0.0`` to the
  error, so candidates are scored on the weighted terms and all three terms are computed only
  for the executed action.

numba is imported with this module, which the model imports only when it builds a fast engine;
``import culture_sim`` does not load it. Kernels are compiled once and cached on disk
(``cache=True``).
"""

from __future__ import annotations

import math
import operator
from typing import NamedTuple

import numba as nb
import numpy as np

from ..alice.library import EFFECT_TOLERANCE, pose, posed_distance
from ..rabit.arm import angle_table
from ..rabit.correspondence import correspondence_matrix, corresponding_joints
from .contract import (
    BUILTIN_GENERATORS,
    EXPLOIT,
    IDLE,
    LEARN,
    SCRIPTED,
    Block,
    Bounds,
    EngineArrays,
)

__all__ = ["FastEngine"]

# Integer columns of a key row (ki); the joint-wise columns follow at offsets held in `ioff`.
# K_AIDX: the model's action as a row of the action distance table (Geometry.dtab), -1: none.
K_EMB, K_NJ, K_ABASE, K_ACOUNT, K_ACAP, K_AIDX = 0, 1, 2, 3, 4, 5
K_FIXED = 6
# `foff`'s action pose column while no key has needed one: every key's model action had a
# row of the action distance table, whose pose (Geometry.upose) stands for it. The first key
# without one adds the columns (_pose_columns).
POSE_IN_TABLE = -2

INITIAL_KEYS = 8  # first key segment of an agent
INITIAL_ACTIONS = 2  # first action segment of a key


# --- what the kernel reads and writes, grouped ---------------------------------------------
class Arms(NamedTuple):
    """The arms and the model's control arrays (read only during a block)."""

    lengths: np.ndarray  # (N, nmax) float
    nj: np.ndarray  # (N,) joint counts
    mode: np.ndarray
    attend: np.ndarray
    start: np.ndarray
    u_offset: np.ndarray
    script_base: np.ndarray  # where each agent's script starts in script_pool
    script_len: np.ndarray
    script_pool: np.ndarray  # (rows, nmax) script actions in units of the step
    noise: np.ndarray  # (N,) copy-noise probability
    noise_off: np.ndarray  # (N,) where its uniforms start in a tick's row


class Motion(NamedTuple):
    """Arm state in units of the step, and what each arm did on the previous tick."""

    state: np.ndarray  # (N, nmax)
    prev_act: np.ndarray  # (N, nmax)
    prev_state: np.ndarray  # (N, nmax)
    prev_eff: np.ndarray  # (N, 2)
    # the history mechanism's memory (Imitator.past), oldest first
    hcnt: np.ndarray  # (N,) ticks remembered
    hemb: np.ndarray  # (N,) embodiment id of the model remembered
    hmact: np.ndarray  # (N, H, nmax) the model's actions
    hmeff: np.ndarray  # (N, H, 2) the model's effects
    hoact: np.ndarray  # (N, H, nmax) own executed actions
    hoeff: np.ndarray  # (N, H, 2) own effects


class Settings(NamedTuple):
    """Each imitator's ALICE settings and embodiment-derived values (zeros: demonstrators)."""

    wts: np.ndarray  # (N, 3) action, state, effect weights
    tau: np.ndarray  # looseness
    proprio: np.ndarray  # bool
    nprop: np.ndarray  # proposals per tick
    gen: np.ndarray  # 0 random, 1 exhaustive
    own_span: np.ndarray  # state span of the arm's own embodiment
    spans: np.ndarray  # (N, 3) metric spans
    emb: np.ndarray  # embodiment id (exact keys match on it)
    hlen: np.ndarray  # alice.history (0: off)
    cslot: np.ndarray  # correspondence slot, -1: App. A's rule
    creflect: np.ndarray  # bool: mirror
    cw: np.ndarray  # (slots, nmax + 1, nmax, nmax) row-normalised matrices by model joints
    crow: np.ndarray  # (slots, nmax + 1, nmax) the compared imitator joints
    cnrows: np.ndarray  # (slots, nmax + 1) how many


class Library(NamedTuple):
    """Every agent's correspondence library: segments of shared key and action pools."""

    kbase: np.ndarray  # first key row of each agent's segment
    kcount: np.ndarray
    kcap: np.ndarray
    nact: np.ndarray  # actions in the agent's library
    top: np.ndarray  # (2,) first free row of the key pool, of the action pool
    ioff: np.ndarray  # (3,) columns of action, state, own state in ki (-1: not stored)
    foff: np.ndarray  # (4,) columns of effect, action pose, state pose, own pose in kf (-1:
    # not stored; the action pose POSE_IN_TABLE: only tabulated keys so far, none stored)
    ki: np.ndarray  # (keys, cols) int32 key rows
    kf: np.ndarray  # (keys, cols) float key rows
    ap: np.ndarray  # (actions, nmax) int8 action pool


class Geometry(NamedTuple):
    """The angle table, joint correspondences and action distances shared by all arms.

    ``dtab[a, b]`` is the mean distance between the joint ends of two unit actions (every
    joint turning by -1, 0 or 1 step) posed from the outstretched state, the first on its
    embodiment as a model, the second as the one compared with it (``_posed_distance``'s
    ``a`` and ``b``). Row ``eoff[e] + code`` is embodiment ``e``'s action of that
    :func:`_unit_code`. The action term of a loose lookup and of scoring reads it instead
    of posing and measuring (the same operations, done once); ``(0, 0)`` when the table
    would be too large (:attr:`FastEngine.max_table_rows`).

    ``upose[r]`` is the pose of the unit action of row ``r`` (``_pose_into``'s numbers): what
    a key of that model action would hold. It outlives a table outgrown by a new embodiment
    (the keys made before keep their rows).
    """

    cos: np.ndarray
    sin: np.ndarray
    step: int
    corr_a: np.ndarray  # corr_a[na, nb, q]: joint of a corresponding to b's
    corr_b: np.ndarray
    eff_tol: float
    eoff: np.ndarray  # (embodiments,) first row of each embodiment's unit actions in dtab
    dtab: np.ndarray  # (S, S) action distances, S the unit actions of all embodiments
    upose: np.ndarray  # (S, 2 nmax) the unit actions' poses


class Segments(NamedTuple):
    """Granularity state (``alice/segments.py``; ``None`` when no imitator reads segments).

    Who cuts its model into segments, every arm's last actions, each imitator's plan, and the
    segment libraries.

    The libraries are append-only pools with one linked list of keys per imitator (in the order
    they were made) and one of sequences per key; ``FastEngine.run`` grows the pools before a
    block by what the block can add, so the kernel never moves them.
    """

    gk: np.ndarray  # (N,) model actions per key (0: single actions)
    gk2: np.ndarray  # (N,) imitator actions per answer
    gend: np.ndarray  # (N,) bool: match the end point only
    tpe: np.ndarray  # (1,) ticks per exposure
    rec_act: np.ndarray  # (N, K, nmax) every arm's last K executed actions (a ring)
    rec_state: np.ndarray  # (N, K, nmax) and states after them
    rec_eff: np.ndarray  # (N, K, 2) and effects
    head: np.ndarray  # (1,) the ring's next slot (its oldest entry)
    plan: np.ndarray  # (N, R2, nmax) the sequence being played
    pmeta: np.ndarray  # (N, 4): r, r', ticks played, whether a plan was ever made
    perr: np.ndarray  # (N, 4) the sequence's errors (recorded every tick of the segment)
    khead: np.ndarray  # (N,) first key row (-1: none)
    ktail: np.ndarray  # (N,) last key row
    kcount: np.ndarray  # (N,) keys
    nact: np.ndarray  # (N,) sequences
    top: np.ndarray  # (2,) first free row of the key pool, of the sequence pool
    ki: np.ndarray  # (keys, S_FIXED + (2K + 1) nmax) int key rows
    kf: np.ndarray  # (keys, 2K + 4K nmax + 2 nmax) float key rows
    sq: np.ndarray  # (sequences, 1 + R2 nmax): next sequence, then the digits
    scr_i: np.ndarray  # (11, max(K, R2), nmax) int scratch (see _segment_decide)
    scr_f: np.ndarray  # (10, K, 2 nmax) float scratch


class Crossings(NamedTuple):
    """Window boundaries inside a block (:class:`.contract.Bounds`) and what they report."""

    tick: np.ndarray  # (M,) ticks relative to the block's first, non-decreasing
    agent: np.ndarray  # (M,)
    reset: np.ndarray  # (M,) bool: restart outstretched
    keys: np.ndarray  # (M,) out: library keys before the boundary tick
    acts: np.ndarray  # (M,) out: library actions


# Integer columns of a segment key row; the percepts' actions, states and the own state follow.
S_EMB, S_NJ, S_R, S_NEXT, S_FIRST, S_LAST, S_COUNT = 0, 1, 2, 3, 4, 5, 6
S_FIXED = 7


# --- small kernels -----------------------------------------------------------------------
#: Compiles a function without numba's reference counting (``_nrt=False``), for the parts of a
#: step that allocate nothing. Every array an inlined helper receives is a new reference,
#: counted up and down with atomic operations at each call: in the kernel's loops over keys and
#: candidates that cost about as much as the arithmetic. A function compiled this way is called
#: (not inlined) and neither it nor the helpers inlined into it count references.
_uncounted = nb.njit(cache=True, _nrt=False)


@nb.njit(cache=True, inline="always")
def _wrap(k, n_angles):
    """``k mod n_angles`` for ``k`` in ``[-n_angles, 2 n_angles)`` (no integer division)."""
    if k >= n_angles:
        return k - n_angles
    if k < 0:
        return k + n_angles
    return k


@nb.njit(cache=True, inline="always")
def _unit_code(digits, row, n):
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
def _pose_into(lengths, i, n, digits, drow, cos, sin, out, orow, off):
    """Joint ends of arm ``i`` (``n`` joints) posed at ``digits[drow]`` into ``out[orow, off:]``.

    ``digits`` hold angles in units of the step (states in ``[0, n_angles)``, actions in
    ``{-1, 0, 1}``); ``out`` receives ``x0, y0, x1, y1, ...``.
    """
    n_angles = cos.shape[0]
    k = 0
    x = 0.0
    y = 0.0
    for q in range(n):
        k = _wrap(k + digits[drow, q], n_angles)
        length = lengths[i, q]
        x = x + length * cos[k]
        y = y + length * sin[k]
        out[orow, off + 2 * q] = x
        out[orow, off + 2 * q + 1] = y


@nb.njit(cache=True, inline="always")
def _posed_distance(a, ra, oa, na, b, rb, ob, nbj, corr_a, corr_b):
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
def _imitator_distance(a, ra, na, b, nbj, corr_a, corr_b, slot, reflect, cw, crow, cnrows):
    """Model pose ``a[ra]`` (``na`` joints) against imitator pose ``b[0]`` under its mapping.

    ``slot < 0``: App. A's rule (:func:`_posed_distance`); else the correspondence matrix of
    ``slot`` (as ``library.corresponded_distance``: targets from the non-zero weights in column
    order, y negated when ``reflect``).
    """
    if slot < 0:
        return _posed_distance(a, ra, 0, na, b, 0, 0, nbj, corr_a, corr_b)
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
        dx = tx - b[0, 2 * i]
        dy = ty - b[0, 2 * i + 1]
        total = total + math.sqrt(dx * dx + dy * dy)
    return total / nr


@_uncounted
def _history_window(i, j, n, m_n, lengths, cos, sin, mo, prev_act, prev_eff, emb_j, hw):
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
    _pose_into(lengths, j, m_n, w_mdig, 0, cos, sin, w_mpose, 0, 0)
    return True


@_uncounted
def _remember(i, j, n, nmax, mo, prev_act, prev_eff, best_a, ex, ey, hlen_i, emb_j):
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
def _effect_distance(ex, ey, fx, fy):
    """Euclidean distance between two tip displacements."""
    dx = ex - fx
    dy = ey - fy
    return math.sqrt(dx * dx + dy * dy)


@nb.njit(cache=True)
def _grow_rows(a, need):
    """``a`` with at least ``need`` rows (doubling), the old rows copied."""
    n = a.shape[0]
    if need <= n:
        return a
    m = max(2 * n, need, 64)
    b = np.zeros((m, a.shape[1]), a.dtype)
    b[:n] = a
    return b


@nb.njit(cache=True)
def _repose_own(lengths, i, n, lib, cos, sin):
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
            k = _wrap(k + ki[r, o_own + q], n_angles)
            x = x + lengths[i, q] * cos[k]
            y = y + lengths[i, q] * sin[k]
            kf[r, o_opose + 2 * q] = x
            kf[r, o_opose + 2 * q + 1] = y


# --- one ALICE step, in four parts -------------------------------------------------------
# The helpers take arrays and scalars: the kernel unpacks the named tuples once per block.
@nb.njit(cache=True, inline="always")
def _exact_lookup(
    kb,
    ke,
    ki,
    kf,
    io,
    fo,
    emb_j,
    i,
    j,
    n,
    m_n,
    wa,
    ws,
    we,
    is_prop,
    prev_act,
    prev_state,
    ex,
    ey,
    state,
    eff_tol,
):
    """Row of the first key in ``kb .. ke - 1`` equal to what model ``j`` did (-1: none).

    Equal on the embodiment and on every weighted component: actions and states joint by
    joint, the effect ``(ex, ey)`` within ``eff_tol``, and with proprioception the imitator's
    own state.
    """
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
            if not _effect_distance(kf[r, o_eff], kf[r, o_eff + 1], ex, ey) <= eff_tol:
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
def _loose_lookup(
    kb,
    ke,
    ki,
    kf,
    fo,
    j,
    n,
    m_n,
    wa,
    ws,
    we,
    span_a,
    span_s,
    span_e,
    th,
    own_span,
    explore,
    filt,
    own,
    p_apose,
    p_spose,
    ex,
    ey,
    corr_a,
    corr_b,
    pj,
    dtab,
    upose,
):
    """Row of the key in ``kb .. ke - 1`` nearest to what model ``j`` did (-1: none).

    Distances are the weighted metrics normalised by the model's spans; exploring, only
    keys within the looseness ``th`` count (and with proprioception only keys made in an own
    state within ``th``, ``filt``). Exploiting, the nearest key counts whatever its distance.
    ``pj``: the model's action as a row of ``dtab`` (-1: not tabulated, posed instead); a
    key's action pose is its table row's in ``upose`` if it has one, else its own.
    """
    o_eff, o_apose, o_spose, o_opose = fo[0], fo[1], fo[2], fo[3]
    entry = -1
    best_d = np.inf
    for r in range(kb, ke):
        if filt:
            od = _posed_distance(own, 0, 0, n, kf, r, o_opose, n, corr_a, corr_b) / own_span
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
                pd = _posed_distance(p_apose, j, 0, m_n, poses, row, col, kn, corr_a, corr_b)
            d = d + wa * pd / span_a
        if ws > 0.0:
            d = (
                d
                + ws
                * _posed_distance(p_spose, j, 0, m_n, kf, r, o_spose, kn, corr_a, corr_b)
                / span_s
            )
        if we > 0.0:
            d = d + we * _effect_distance(ex, ey, kf[r, o_eff], kf[r, o_eff + 1]) / span_e
        if d < best_d and ((not explore) or d <= th):
            entry = r
            best_d = d
    return entry


@_uncounted
def _lookup(
    i, j, n, m_n, explore, kb, ke, ki, kf, io, fo, wts, spans, tau, own_span, proprio, emb,
    own, state, prev_act, prev_state, prev_eff, p_apose, p_spose, eff_tol, corr_a, corr_b, pj,
    dtab, upose,
):  # fmt: skip
    """Row of imitator ``i``'s key for what model ``j`` did (-1: none), rows ``kb .. ke - 1``.

    Exploring with looseness 0, the first equal key (:func:`_exact_lookup`); otherwise the
    nearest (:func:`_loose_lookup`). One call for both: an array passed to the calls of two
    branches is counted at every step, whichever branch runs.
    """
    wa, ws, we = wts[i, 0], wts[i, 1], wts[i, 2]
    ex, ey = prev_eff[j, 0], prev_eff[j, 1]
    if explore and tau[i] == 0.0:
        return _exact_lookup(
            kb, ke, ki, kf, io, fo, emb[j], i, j, n, m_n, wa, ws, we, proprio[i], prev_act,
            prev_state, ex, ey, state, eff_tol,
        )  # fmt: skip
    return _loose_lookup(
        kb, ke, ki, kf, fo, j, n, m_n, wa, ws, we, spans[j, 0], spans[j, 1], spans[j, 2],
        tau[i], own_span[i], explore, proprio[i] and explore, own, p_apose, p_spose, ex, ey,
        corr_a, corr_b, pj, dtab, upose,
    )  # fmt: skip


@_uncounted
def _score(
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
        e_a = 0.0
        e_s = 0.0
        e_e = 0.0
        if wa != 0.0:
            if pj >= 0:
                e_a = dtab[pj, irow + _unit_code(cand, 0, n)]
            else:
                _pose_into(lengths, i, n, cand, 0, cos, sin, cand_a, 0, 0)
                e_a = _posed_distance(p_apose, j, 0, m_n, cand_a, 0, 0, n, corr_a, corr_b)
        if posed_after:
            for q in range(n):
                after[0, q] = _wrap(state[i, q] + cand[0, q], n_angles)
            _pose_into(lengths, i, n, after, 0, cos, sin, cand_s, 0, 0)
            if ws != 0.0:
                e_s = _posed_distance(p_spose, j, 0, m_n, cand_s, 0, 0, n, corr_a, corr_b)
            if we != 0.0:
                ex = cand_s[0, 2 * (n - 1)] - own_x
                ey = cand_s[0, 2 * (n - 1) + 1] - own_y
                e_e = _effect_distance(ex0, ey0, ex, ey)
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
            best_ea = dtab[pj, irow + _unit_code(best_a, 0, n)]
        else:
            _pose_into(lengths, i, n, best_a, 0, cos, sin, cand_a, 0, 0)
            best_ea = _posed_distance(p_apose, j, 0, m_n, cand_a, 0, 0, n, corr_a, corr_b)
    if not posed_after:
        for q in range(n):
            after[0, q] = _wrap(state[i, q] + best_a[0, q], n_angles)
        _pose_into(lengths, i, n, after, 0, cos, sin, best_s, 0, 0)
    if ws == 0.0:
        best_es = _posed_distance(p_spose, j, 0, m_n, best_s, 0, 0, n, corr_a, corr_b)
    if we == 0.0:
        ex = best_s[0, 2 * (n - 1)] - own_x
        ey = best_s[0, 2 * (n - 1) + 1] - own_y
        best_ee = _effect_distance(ex0, ey0, ex, ey)
    return best, best_e, best_ea, best_es, best_ee


@_uncounted
def _score_beyond(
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
    imitator's correspondence (:func:`_imitator_distance`; ``ex0, ey0`` come mirrored already);
    with ``hist`` the history window ``hw`` (:func:`_history_window`) adds its score.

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
        e_a = 0.0
        e_s = 0.0
        e_e = 0.0
        if wa != 0.0:
            _pose_into(lengths, i, n, cand, 0, cos, sin, cand_a, 0, 0)
            e_a = _imitator_distance(
                p_apose, j, m_n, cand_a, n, corr_a, corr_b, slot, refl, cw, crow, cnrows
            )
        if posed_after:
            for q in range(n):
                after[0, q] = _wrap(state[i, q] + cand[0, q], n_angles)
            _pose_into(lengths, i, n, after, 0, cos, sin, cand_s, 0, 0)
            if ws != 0.0:
                e_s = _imitator_distance(
                    p_spose, j, m_n, cand_s, n, corr_a, corr_b, slot, refl, cw, crow, cnrows
                )
            if we != 0.0:
                ex = cand_s[0, 2 * (n - 1)] - own_x
                ey = cand_s[0, 2 * (n - 1) + 1] - own_y
                e_e = _effect_distance(ex0, ey0, ex, ey)
        e = wa * e_a + ws * e_s + we * e_e
        score = e
        if hist:  # the window's score too (a zero weight adds exactly 0.0)
            h_a = 0.0
            h_e = 0.0
            if wa != 0.0:
                for q in range(n):
                    w_tot[0, q] = _wrap(w_odig[0, q] + cand[0, q], n_angles)
                _pose_into(lengths, i, n, w_tot, 0, cos, sin, w_opose, 0, 0)
                h_a = _imitator_distance(
                    w_mpose, 0, m_n, w_opose, n, corr_a, corr_b, slot, refl, cw, crow, cnrows
                )
            if we != 0.0:
                my = -w_sums[1] if refl else w_sums[1]
                h_e = _effect_distance(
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
        _pose_into(lengths, i, n, best_a, 0, cos, sin, cand_a, 0, 0)
        best_ea = _imitator_distance(
            p_apose, j, m_n, cand_a, n, corr_a, corr_b, slot, refl, cw, crow, cnrows
        )
    if not posed_after:
        for q in range(n):
            after[0, q] = _wrap(state[i, q] + best_a[0, q], n_angles)
        _pose_into(lengths, i, n, after, 0, cos, sin, best_s, 0, 0)
    if ws == 0.0:
        best_es = _imitator_distance(
            p_spose, j, m_n, best_s, n, corr_a, corr_b, slot, refl, cw, crow, cnrows
        )
    if we == 0.0:
        ex = best_s[0, 2 * (n - 1)] - own_x
        ey = best_s[0, 2 * (n - 1) + 1] - own_y
        best_ee = _effect_distance(ex0, ey0, ex, ey)
    return best, best_e, best_ea, best_es, best_ee


@nb.njit(cache=True)
def _key_room(ki, kf, kbase, kcap, top, cap):
    """The key pools with room for ``cap`` rows at ``top[0]`` (they may have moved).

    A full segment moves to the top doubled and leaves its old rows unused. When the pools
    are full and those rows are at least a quarter of the rows in use, the segments are first
    packed down over them (in pool order, each agent's keys in their order; rows above the
    top are zero, as in fresh pools), so the pools grow with the keys held rather than with
    every segment ever made.
    """
    if top[0] + cap <= min(ki.shape[0], kf.shape[0]):  # (kf is narrower once widened)
        return ki, kf
    _pack_keys(ki, kf, kbase, kcap, top)
    return _grow_rows(ki, top[0] + cap), _grow_rows(kf, top[0] + cap)


@nb.njit(cache=True)
def _pack_keys(ki, kf, kbase, kcap, top):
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
def _pose_columns(kf, fo, rows, width):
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
def _add_key(
    i,
    j,
    n,
    m_n,
    emb_j,
    kbase,
    kcount,
    kcap,
    nact,
    top,
    io,
    fo,
    ki,
    kf,
    ap,
    prev_act,
    prev_state,
    prev_eff,
    state,
    p_apose,
    p_spose,
    own,
    best_a,
    pj,
):
    """A new key of agent ``i`` for what model ``j`` did, holding the executed ``best_a``.

    ``pj``: the model's action as a row of the action distance table (-1: none; the key
    then holds the action's pose).

    Returns:
        ``(ki, kf, ap)``: the pools (they may have moved).
    """
    o_act, o_st, o_own = io[0], io[1], io[2]
    if kcount[i] == kcap[i]:  # move the key segment, doubled
        cap = max(INITIAL_KEYS, 2 * kcap[i])
        ki, kf = _key_room(ki, kf, kbase, kcap, top, cap)
        for r in range(kcount[i]):
            ki[top[0] + r] = ki[kbase[i] + r]
            kf[top[0] + r] = kf[kbase[i] + r]
        kbase[i] = top[0]
        kcap[i] = cap
        top[0] += cap
    if pj < 0 and fo[1] == POSE_IN_TABLE:
        kf = _pose_columns(kf, fo, top[0], p_apose.shape[1])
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
    ap = _grow_rows(ap, top[1] + INITIAL_ACTIONS)
    ki[r, K_ABASE] = top[1]
    ki[r, K_ACOUNT] = 1
    ki[r, K_ACAP] = INITIAL_ACTIONS
    for q in range(n):
        ap[top[1], q] = best_a[0, q]
    top[1] += INITIAL_ACTIONS
    nact[i] += 1
    return ki, kf, ap


@nb.njit(cache=True, inline="always")
def _add_action(i, entry, n, nact, top, ki, ap, best_a):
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
        ap = _grow_rows(ap, top[1] + cap)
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


# --- granularity: segments of model actions answered by sequences (alice/segments.py) -------
@nb.njit(cache=True, inline="always")
def _pose_any(lengths, i, n, digits, drow, cos, sin, out, orow, off):
    """:func:`_pose_into` for any integer digits (a tick's sum of several actions)."""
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


@nb.njit(cache=True, inline="always")
def _segment_error(i, j, n, m_n, r, r2, lengths, state, cand, sg, st, geo, bound):
    """``segments.sequence_error`` of ``cand[:r2]`` against the segment in ``sg``'s scratch.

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
    slot, refl = st.cslot[i], st.creflect[i]
    cw, crow, cnrows, corr_a, corr_b = st.cw, st.crow, st.cnrows, geo.corr_a, geo.corr_b
    for q in range(n):
        cur[0, q] = state[i, q]
    _pose_into(lengths, i, n, cur, 0, cos, sin, tmp, 0, 0)  # tmp: the posed current state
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
        # is the same for every candidate: _model_points)
        for q in range(n):
            oacc[0, q] = 0
        ox = 0.0
        oy = 0.0
        for w in range(u0, u):
            for q in range(n):
                cur[0, q] = _wrap(cur[0, q] + cand[w, q], n_angles)
                oacc[0, q] += cand[w, q]
                csum[0, q] += cand[w, q]
            _pose_into(lengths, i, n, cur, 0, cos, sin, tmp, 0, 0)
            nx_, ny_ = tmp[0, 2 * (n - 1)], tmp[0, 2 * (n - 1) + 1]
            ox = ox + (nx_ - tx)
            oy = oy + (ny_ - ty)
            dxa = dxa + (nx_ - tx)
            dya = dya + (ny_ - ty)
            tx, ty = nx_, ny_
        _pose_any(lengths, i, n, oacc, 0, cos, sin, opose, 0, 0)
        ea = _imitator_distance(
            pm_pose, p, m_n, opose, n, corr_a, corr_b, slot, refl, cw, crow, cnrows
        )
        if (tot0 + wa * ea) / npts >= bound:  # a lower bound of this point's total
            return True, tot0, tot1, tot2, tot3, es, dxa, dya
        ee = _effect_distance(pm_eff[p, 0], pm_eff[p, 1], ox, oy)
        es = _imitator_distance(
            s_spose, v - 1, m_n, tmp, n, corr_a, corr_b, slot, refl, cw, crow, cnrows
        )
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
def _model_points(i, j, m_n, r, lengths, sg, st, geo):
    """The model's side of every aligned point: its composite action posed, its displacement.

    Into ``sg.scr_f[8]`` (row ``p``: the pose of the actions summed since the previous point)
    and ``sg.scr_f[9]`` (row ``p``: their effects summed, y negated under ``mirror``).
    """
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
        _pose_any(lengths, j, m_n, macc, 0, geo.cos, geo.sin, pm_pose, p, 0)
        if st.cslot[i] >= 0 and st.creflect[i]:
            my = -my
        pm_eff[p, 0] = mx
        pm_eff[p, 1] = my
        v0 = v


@nb.njit(cache=True, inline="always")
def _segment_lookup(i, j, n, m_n, r, explore, state, own, sg, st, geo):
    """``SegmentLibrary.lookup``: the key row matching the segment in scratch (-1: none)."""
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
                    d = _effect_distance(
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
            od = _posed_distance(own, 0, 0, n, kf, row, f_opose, n, geo.corr_a, geo.corr_b)
            skip = od / st.own_span[i] > th
        if not skip:
            kn = ki[row, S_NJ]
            tot = 0.0
            for v in range(r):
                d = 0.0
                if wa > 0.0:
                    pd = _posed_distance(
                        s_apose, v, 0, m_n, kf, row, f_apose + v * 2 * nmax, kn, geo.corr_a,
                        geo.corr_b,
                    )  # fmt: skip
                    d = d + wa * pd / st.spans[j, 0]
                if ws > 0.0:
                    pd = _posed_distance(
                        s_spose, v, 0, m_n, kf, row, f_spose + v * 2 * nmax, kn, geo.corr_a,
                        geo.corr_b,
                    )  # fmt: skip
                    d = d + ws * pd / st.spans[j, 1]
                if we > 0.0:
                    ed = _effect_distance(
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
def _add_sequence(sg, seq, r2, nmax):
    """A new row of the sequence pool holding ``seq[:r2]`` (its successor: none)."""
    s = sg.top[1]
    sg.top[1] += 1
    sg.sq[s, 0] = -1
    for u in range(r2):
        for q in range(nmax):
            sg.sq[s, 1 + u * nmax + q] = seq[u, q]
    return s


@nb.njit(cache=True, inline="always")
def _segment_learn(i, j, n, m_n, r, r2, entry, best, n_known, state, own, sg, st):
    """Store the chosen sequence: a new key for the segment, or a new sequence of ``entry``."""
    ki, kf, sq = sg.ki, sg.kf, sg.sq
    nmax, K = sg.rec_act.shape[2], sg.rec_act.shape[1]
    seq = sg.scr_i[3]
    if entry < 0:
        row = sg.top[0]
        sg.top[0] += 1
        s = _add_sequence(sg, seq, r2, nmax)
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
    s = _add_sequence(sg, seq, r2, nmax)
    sq[ki[entry, S_LAST], 0] = s
    ki[entry, S_LAST] = s
    ki[entry, S_COUNT] += 1
    sg.nact[i] += 1


@nb.njit(cache=True, inline="always")
def _segment_decide(i, j, r, explore, kt, uniforms, lo, lengths, nj, mo, own, st, geo, sg):
    """``ReferenceEngine._imitate_segment``'s decision: read, look up, score, learn, plan.

    The segment is model ``j``'s last ``k`` actions (oldest first), its first ``r``; the
    candidates are the entry's sequences then the proposals (``random``: ``r'`` actions each
    from ``uniforms[kt, lo:]``; exhaustive: every sequence, first action most significant).
    With ``alice.history`` the window over the last ``h`` segments (``Imitator._segment_window``,
    the memory in ``mo``'s history arrays, one entry per segment) adds its score.
    """
    state = mo.state
    cos, sin = geo.cos, geo.sin
    n, m_n = nj[i], nj[j]
    nmax, K = sg.rec_act.shape[2], sg.rec_act.shape[1]
    k, k2 = sg.gk[i], sg.gk2[i]
    r2 = -(-r * k2 // k)
    s_act, s_st, cand, bseq = sg.scr_i[0], sg.scr_i[1], sg.scr_i[2], sg.scr_i[3]
    s_apose, s_spose, s_eff = sg.scr_f[0], sg.scr_f[1], sg.scr_f[5]
    for v in range(r):
        slot = ((sg.head[0] - k + v) % K + K) % K
        for q in range(nmax):
            s_act[v, q] = sg.rec_act[j, slot, q]
            s_st[v, q] = sg.rec_state[j, slot, q]
        s_eff[v, 0] = sg.rec_eff[j, slot, 0]
        s_eff[v, 1] = sg.rec_eff[j, slot, 1]
        _pose_any(lengths, j, m_n, s_act, v, cos, sin, s_apose, v, 0)
        _pose_any(lengths, j, m_n, s_st, v, cos, sin, s_spose, v, 0)
    # the history window: the remembered segments' sums, then this segment's
    n_angles = cos.shape[0]
    hlen = st.hlen[i]
    wm, wo, w_tot = sg.scr_i[8], sg.scr_i[9], sg.scr_i[10]
    wm_pose, wo_pose = sg.scr_f[6], sg.scr_f[7]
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
        _pose_any(lengths, j, m_n, wm, 0, cos, sin, wm_pose, 0, 0)
    _model_points(i, j, m_n, r, lengths, sg, st, geo)
    entry = _segment_lookup(i, j, n, m_n, r, explore, state, own, sg, st, geo)
    n_known = 0
    srow = -1
    if entry >= 0:
        n_known = sg.ki[entry, S_COUNT]
        srow = sg.ki[entry, S_FIRST]
    n_props = 0
    if explore or n_known == 0:
        n_props = st.nprop[i] if st.gen[i] == 0 else 3 ** (n * r2)
    best = -1
    best_score = np.inf
    best_e = np.inf
    errs = (0.0, 0.0, 0.0)
    bdx, bdy = 0.0, 0.0
    wa, ws, we = st.wts[i, 0], st.wts[i, 1], st.wts[i, 2]
    for c in range(n_known + n_props):
        if c < n_known:
            for u in range(r2):
                for q in range(n):
                    cand[u, q] = sg.sq[srow, 1 + u * nmax + q]
            srow = sg.sq[srow, 0]
        elif st.gen[i] == 0:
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
        stopped, e, e_a, e_s, e_e, es_end, dxa, dya = _segment_error(
            i, j, n, m_n, r, r2, lengths, state, cand, sg, st, geo, best_score
        )
        if stopped:  # its error alone reaches the best score: it cannot win
            continue
        score = e
        if hist:  # the window closed by this candidate (as Imitator._segment_window_terms)
            for q in range(n):
                w_tot[0, q] = ((wo[0, q] + sg.scr_i[7, 0, q]) % n_angles + n_angles) % n_angles
            _pose_any(lengths, i, n, w_tot, 0, cos, sin, wo_pose, 0, 0)
            h_a = _imitator_distance(
                wm_pose, 0, m_n, wo_pose, n, geo.corr_a, geo.corr_b, st.cslot[i], st.creflect[i],
                st.cw, st.crow, st.cnrows,
            )  # fmt: skip
            h_e = _effect_distance(wmx, wmy, wox + dxa, woy + dya)
            score = e + (wa * h_a + ws * es_end + we * h_e)
        if score < best_score:
            best = c
            best_score = score
            best_e = e
            errs = (e_a, e_s, e_e)
            bdx, bdy = dxa, dya
            for u in range(r2):
                for q in range(nmax):
                    bseq[u, q] = cand[u, q] if q < n else 0
    if explore:
        _segment_learn(i, j, n, m_n, r, r2, entry, best, n_known, state, own, sg, st)
    if hlen > 0:  # remember this segment and the chosen sequence, dropping the oldest
        k_ = mo.hcnt[i]
        if k_ == hlen:
            for h in range(k_ - 1):
                for q in range(nmax):
                    mo.hmact[i, h, q] = mo.hmact[i, h + 1, q]
                    mo.hoact[i, h, q] = mo.hoact[i, h + 1, q]
                for c in range(2):
                    mo.hmeff[i, h, c] = mo.hmeff[i, h + 1, c]
                    mo.hoeff[i, h, c] = mo.hoeff[i, h + 1, c]
            k_ -= 1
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
    for u in range(r2):
        for q in range(nmax):
            sg.plan[i, u, q] = bseq[u, q]
    sg.pmeta[i, 0] = r
    sg.pmeta[i, 1] = r2
    sg.pmeta[i, 2] = 0
    sg.pmeta[i, 3] = 1
    sg.perr[i, 0] = best_e
    sg.perr[i, 1] = errs[0]
    sg.perr[i, 2] = errs[1]
    sg.perr[i, 3] = errs[2]


@nb.njit(cache=True, inline="always")
def _segment_tick(t, kt, i, explore, uniforms, ar, mo, own, st, geo, sg, best_a):
    """One tick of a segmenting imitator: decide at a segment's start, then play the plan.

    Writes this tick's share of the sequence, summed, into ``best_a`` (zeros when the plan
    is played out).
    """
    T = sg.tpe[0]
    k = sg.gk[i]
    tau = ((t - ar.start[i]) % T + T) % T
    if tau % k == 0 or sg.pmeta[i, 3] == 0:
        r = k if k < T - tau else T - tau
        _segment_decide(
            i, ar.attend[i], r, explore, kt, uniforms, ar.u_offset[i], ar.lengths, ar.nj, mo,
            own, st, geo, sg,
        )  # fmt: skip
    r, r2, v = sg.pmeta[i, 0], sg.pmeta[i, 1], sg.pmeta[i, 2]
    for q in range(best_a.shape[1]):
        best_a[0, q] = 0
    if v < r:
        for u in range(-(-v * r2 // r), -(-(v + 1) * r2 // r)):
            for q in range(ar.nj[i]):
                best_a[0, q] += sg.plan[i, u, q]
        sg.pmeta[i, 2] = v + 1


@nb.njit(cache=True)
def _repose_segment_keys(lengths, i, n, sg, cos, sin):
    """Pose the own states of agent ``i``'s segment keys with its current lengths."""
    nmax, K = sg.rec_act.shape[2], sg.rec_act.shape[1]
    o_own, f_opose = S_FIXED + 2 * K * nmax, 2 * K + 4 * K * nmax
    row = sg.khead[i]
    while row >= 0:
        _pose_any(lengths, i, n, sg.ki[row : row + 1, o_own:], 0, cos, sin, sg.kf, row, f_opose)
        row = sg.ki[row, S_NEXT]


# --- the block kernel ---------------------------------------------------------------------
@_uncounted
def _pose_arms(
    lengths, nj, state, own_all, observed, prev_act, prev_state, summed, cos, sin, geo_rows
):
    """A tick's poses: every arm's own (``own_all``) and what each watched arm did before.

    ``geo_rows = (p_apose, p_spose, eoff, emb, dtab, pidx)``: the watched arms' previous
    action and state posed, and that action as a row of ``dtab`` (``pidx``, -1: none).
    ``summed``: an action may be the sum of several (granularity), posed as any digits.
    """
    p_apose, p_spose, eoff, emb, dtab, pidx = geo_rows
    for i in range(nj.shape[0]):
        _pose_into(lengths, i, nj[i], state, i, cos, sin, own_all, i, 0)
    for jj in range(observed.shape[0]):
        j = observed[jj]
        if summed:
            _pose_any(lengths, j, nj[j], prev_act, j, cos, sin, p_apose, j, 0)
        else:
            _pose_into(lengths, j, nj[j], prev_act, j, cos, sin, p_apose, j, 0)
        _pose_into(lengths, j, nj[j], prev_state, j, cos, sin, p_spose, j, 0)
        if dtab.shape[0] > 0:
            c = _unit_code(prev_act, j, nj[j])
            pidx[j] = eoff[emb[j]] + c if c >= 0 else -1


@nb.njit(cache=True)
def _run_block(
    t0, t1, uniforms, out_act, out_state, out_tip, out_err, ar, mo, st, lib, geo, sg, cx
):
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
    hlen, cslot, creflect = st.hlen, st.cslot, st.creflect
    cw, crow, cnrows = st.cw, st.crow, st.cnrows
    p_apose = np.zeros((n_agents, 2 * nmax))
    p_spose = np.zeros((n_agents, 2 * nmax))
    own = np.zeros((1, 2 * nmax))
    cand = np.zeros((1, nmax), np.int64)
    cand_a = np.zeros((1, 2 * nmax))
    after = np.zeros((1, nmax), np.int64)
    cand_s = np.zeros((1, 2 * nmax))
    best_a = np.zeros((1, nmax), np.int64)
    best_s = np.zeros((1, 2 * nmax))
    after_p = np.zeros((1, 2 * nmax))
    scratch = (
        cand,
        cand_a,
        after,
        cand_s,
        np.zeros((1, nmax), np.int64),
        np.zeros((1, 2 * nmax)),
        best_a,
        best_s,
    )
    scored = (cand, cand_a, after, cand_s, best_a, best_s)
    cm = (cslot, creflect, cw, crow, cnrows)
    hw = (
        np.zeros((1, nmax), np.int64),
        np.zeros((1, 2 * nmax)),
        np.zeros((1, nmax), np.int64),
        np.zeros(4),
    )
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
        _pose_arms(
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
                    _segment_tick(t, kt, i, explore, uniforms, ar, mo, own, st, geo, sg, best_a)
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
                ex0, ey0 = prev_eff[j, 0], prev_eff[j, 1]
                kb, ke = kbase[i], kbase[i] + kcount[i]
                pj = pidx[j]
                # 1. lookup
                entry = _lookup(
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
                sy0 = -ey0 if creflect[i] else ey0
                hist = hlen[i] > 0 and _history_window(
                    i, j, n, m_n, lengths, cos, sin, mo, prev_act, prev_eff, emb[j], hw
                )
                if cslot[i] < 0 and not hist:  # the paper's metric
                    best, e, e_a, e_s, e_e = _score(
                        i,
                        j,
                        n,
                        m_n,
                        wts,
                        n_known + n_props,
                        ap,
                        abase,
                        n_known,
                        gen[i] == 0,
                        uniforms,
                        kt,
                        u_offset[i],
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
                        scored,
                        pj,
                        eoff[emb[i]],
                        dtab,
                    )
                else:  # a correspondence or the history window
                    best, e, e_a, e_s, e_e = _score_beyond(
                        i,
                        j,
                        n,
                        m_n,
                        wts,
                        n_known + n_props,
                        ap,
                        abase,
                        n_known,
                        gen[i] == 0,
                        uniforms,
                        kt,
                        u_offset[i],
                        state,
                        own,
                        ex0,
                        sy0,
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
                    )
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
                    _remember(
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
                    state[i, q] = _wrap(state[i, q] + best_a[0, q], n_angles)
            else:  # possibly a sum of several actions
                for q in range(n):
                    state[i, q] = ((state[i, q] + best_a[0, q]) % n_angles + n_angles) % n_angles
            if have_tip:
                tx = best_s[0, 2 * (n - 1)]
                ty = best_s[0, 2 * (n - 1) + 1]
            else:
                _pose_into(lengths, i, n, state, i, cos, sin, after_p, 0, 0)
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
                ki, kf, ap = _add_key(
                    i, j, n, nj[j], emb[j], kbase, kcount, kcap, nact, top, io, fo, ki, kf, ap,
                    prev_act, prev_state, prev_eff, learn_state, p_apose, p_spose, own, best_a,
                    pidx[j],
                )  # fmt: skip
            else:  # a key's rows keep their order within the segment when the pools move
                ap = _add_action(i, kbase[i] + learn_entry[i], n, nact, top, ki, ap, best_a)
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
def _fold_block(
    t0,
    T,
    actions,
    errors,
    active,
    start,
    windows,
    attend,
    last_actions,
    beh,
    seen,
    err,
    imitators,
    step,
    codes,
    out_beh,
    out_seen,
    out_err,
):
    """The model's per-block bookkeeping (``CultureModel._record``) in one pass.

    For each active agent and each of its live ticks (inside one of its recorded windows):
    the executed action into ``beh[i, offset]``, the model's previous action into
    ``seen[i, offset]`` and the tick's errors (NaN as 0) added to ``err[i]`` tick by tick.
    A window that ends inside the block (its boundary performed by the kernel, see
    :class:`Crossings`) is copied out, in closing order (by tick, then agent), into the next
    rows of ``out_beh``, ``out_seen`` and ``out_err``, and the next window's sums start at 0.
    ``codes`` receives the imitators' action codes (``measures.action_codes``).

    Returns:
        The number of windows copied out.
    """
    b = actions.shape[0]
    nmax = actions.shape[2]
    w = 0
    for k in range(b):
        for a in range(active.shape[0]):
            i = active[a]
            d = t0 + k - start[i]
            if d < 0 or d // T >= windows[i]:
                continue
            j = attend[i]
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
                for u in range(T):
                    for q in range(nmax):
                        out_beh[w, u, q] = beh[i, u, q]
                        out_seen[w, u, q] = seen[i, u, q]
                for q in range(4):
                    out_err[w, q] = err[i, q]
                w += 1
    for k in range(b):
        for a in range(imitators.shape[0]):
            i = imitators[a]
            c = 0
            wq = 1
            for q in range(nmax):
                c += (actions[k, i, q] // step + 1) * wq
                wq *= 3
            codes[k, a] = c
    return w


# --- the engine --------------------------------------------------------------------------
class FastEngine:
    """Compiled engine: the interface of ``ReferenceEngine``, the same numbers bit for bit.

    Args:
        arrays: What the model hands its engine (:class:`.contract.EngineArrays`).
    """

    name = "fast"
    #: window boundaries that only restart arms can be performed inside a block
    takes_bounds = True
    #: the most unit actions of all embodiments together whose distances are tabulated
    #: (:class:`Geometry`; the table holds their square: 1,024 rows are 8 MB); beyond, the
    #: kernel poses and measures each action term itself
    max_table_rows = 1024
    #: key rows and action rows reserved per imitator in the library pools (see
    #: :meth:`_pool_room`; the 10^5-arm Watts-Strogatz population uses about 16 and 56)
    key_rows_reserved = 32
    action_rows_reserved = 96

    def __init__(self, arrays: EngineArrays):
        self.arrays = a = arrays
        n, nmax = a.n_agents, a.n_max
        self.step = int(a.step)
        cos, sin = angle_table(self.step)
        self._cos_list, self._sin_list = cos, sin
        self.geometry = Geometry(
            np.array(cos),
            np.array(sin),
            self.step,
            *_correspondences(nmax),
            EFFECT_TOLERANCE,
            np.zeros(0, np.int64),
            np.zeros((0, 0)),
            np.zeros((0, 2 * nmax)),
        )
        self._tabulated = 0  # embodiments in the action distance table
        # all arm state in units of the step
        hlen = np.array([0 if s is None else s.history for s in a.settings], np.int64)
        hmax = int(hlen.max(initial=0))  # (no remembered ticks without the mechanism)
        self.motion = Motion(
            np.zeros((n, nmax), np.int64),
            np.zeros((n, nmax), np.int64),
            np.zeros((n, nmax), np.int64),
            np.zeros((n, 2)),
            np.zeros(n, np.int64),
            np.full(n, -1, np.int64),
            np.zeros((n, hmax, nmax), np.int64),
            np.zeros((n, hmax, 2)),
            np.zeros((n, hmax, nmax), np.int64),
            np.zeros((n, hmax, 2)),
        )
        # settings (zeros for demonstrators)
        wts, tau = np.zeros((n, 3)), np.zeros(n)
        proprio, nprop, gen = np.zeros(n, np.bool_), np.zeros(n, np.int64), np.zeros(n, np.int64)
        for i, s in enumerate(a.settings):
            if s is None:
                continue
            wts[i] = (s.metric.action, s.metric.state, s.metric.effect)
            tau[i] = s.looseness
            proprio[i] = s.proprioception
            nprop[i] = s.proposals
            if s.generator not in BUILTIN_GENERATORS:
                raise ValueError(f"the fast engine cannot run generator {s.generator!r}")
            gen[i] = BUILTIN_GENERATORS.index(s.generator)
        self.settings = Settings(
            wts,
            tau,
            proprio,
            nprop,
            gen,
            np.ones(n),
            np.ones((n, 3)),
            np.zeros(n, np.int64),
            hlen,
            *_mappings(a),
        )
        imi = np.array([s is not None for s in a.settings], bool)
        exact = imi & (tau == 0)
        # embodiment ids, and whether the action distance table will hold the first ones
        self._emb_ids: dict[tuple[float, ...], int] = {}
        self._own_span_cache: dict[tuple[float, ...], float] = {}
        self._refresh_embodiment(range(n))
        tabulated = sum(3 ** len(x) for x in self._emb_ids) <= self.max_table_rows
        # which key components are stored (column offsets; -1 = not stored)
        widths_i = [
            (exact & (wts[:, 0] > 0)).any(),
            (exact & (wts[:, 1] > 0)).any(),
            (imi & proprio).any(),
        ]
        ioff = np.full(3, -1, np.int64)
        col = K_FIXED
        for c, used in enumerate(widths_i):
            if used:
                ioff[c] = col
                col += nmax
        n_icols = col
        weighs_action = (wts[:, 0] > 0).any()
        widths_f = [
            (2, (wts[:, 2] > 0).any()),
            (2 * nmax, weighs_action and not tabulated),
            (2 * nmax, (wts[:, 1] > 0).any()),
            (2 * nmax, (imi & proprio & (tau > 0)).any()),
        ]
        foff = np.full(4, -1, np.int64)
        col = 0
        for c, (w, used) in enumerate(widths_f):
            if used:
                foff[c] = col
                col += w
        n_fcols = col
        if weighs_action and tabulated:  # the table's poses stand for the keys' (upose)
            foff[1] = POSE_IN_TABLE
        # the pools are reserved at once for what a population's libraries usually reach:
        # numpy's zeros of a large array are pages the system maps when first written, so the
        # rows never used cost no memory, and the kernel seldom has to grow a pool (a copy:
        # the old and the new pool at once, the new one written in full)
        n_imi = int(imi.sum())
        self.library = Library(
            np.zeros(n, np.int64),
            np.zeros(n, np.int64),
            np.zeros(n, np.int64),
            np.zeros(n, np.int64),
            np.zeros(2, np.int64),
            ioff,
            foff,
            np.zeros((self.key_rows_reserved * n_imi, n_icols), np.int32),
            np.zeros((self.key_rows_reserved * n_imi, n_fcols)),
            np.zeros((self.action_rows_reserved * n_imi, nmax), np.int8),
        )
        self.segments = _segments(a)
        # scripts, packed on demand
        self._script_refs: list = [None] * n
        self._scripts = (np.zeros(n, np.int64), np.ones(n, np.int64), np.zeros((0, nmax), np.int64))
        none = np.zeros(0, np.int64)
        self._no_crossings = Crossings(none, none, np.zeros(0, np.bool_), none, none)

    @property
    def state(self) -> np.ndarray:
        """``(N, n_max)`` arm states in units of the step."""
        return self.motion.state

    # --- embodiment ------------------------------------------------------------------
    def _refresh_embodiment(self, idx) -> None:
        a, st = self.arrays, self.settings
        for i in idx:
            i = int(i)
            lengths = tuple(a.lengths[i, : a.n_joints[i]].tolist())
            st.emb[i] = self._emb_ids.setdefault(lengths, len(self._emb_ids))
            st.spans[i] = a.spans_of(i)
            span = self._own_span_cache.get(lengths)
            if span is None:  # as Imitator.set_lengths computes it
                straight = [0] * len(lengths)
                turned = [180] + [0] * (len(lengths) - 1)
                span = posed_distance(
                    pose(lengths, straight, self._cos_list, self._sin_list, self.step),
                    pose(lengths, turned, self._cos_list, self._sin_list, self.step),
                )
                self._own_span_cache[lengths] = span
            st.own_span[i] = span

    # --- control between blocks --------------------------------------------------------
    def reset(self, idx) -> None:
        """Put arms back in the outstretched initial state (the history restarts)."""
        self.motion.state[np.atleast_1d(idx)] = 0
        self.motion.hcnt[np.atleast_1d(idx)] = 0

    def set_lengths(self, idx) -> None:
        """Take the arms' current lengths from the arrays (embodiment change)."""
        idx = np.atleast_1d(idx)
        self._refresh_embodiment(idx)
        self.motion.hcnt[idx] = 0  # remembered effects were made with the old lengths
        a, geo, sg = self.arrays, self.geometry, self.segments
        if self.library.foff[3] >= 0:
            for i in idx:
                if self.settings.proprio[i]:
                    _repose_own(
                        a.lengths, int(i), int(a.n_joints[i]), self.library, geo.cos, geo.sin
                    )
        if sg is not None:
            for i in idx:
                if sg.gk[i] > 0 and self.settings.proprio[i]:
                    _repose_segment_keys(
                        a.lengths, int(i), int(a.n_joints[i]), sg, geo.cos, geo.sin
                    )

    def replace(self, idx) -> None:
        """Naive learners take over imitators ``idx`` (their key segments are reused).

        Empty library, outstretched, with the current lengths.
        """
        idx = np.atleast_1d(idx)
        self.motion.state[idx] = 0
        self.motion.hcnt[idx] = 0  # nothing remembered
        self.library.kcount[idx] = 0
        self.library.nact[idx] = 0
        sg = self.segments
        if sg is not None:  # the old keys stay in the pools, unlinked
            sg.khead[idx], sg.ktail[idx], sg.kcount[idx], sg.nact[idx] = -1, -1, 0, 0
        self._refresh_embodiment(idx)

    def state_of(self, i: int) -> np.ndarray:
        """Current state of arm ``i`` (degrees)."""
        return self.motion.state[i, : self.arrays.n_joints[i]] * self.step

    def library_counts(self, idx) -> tuple[np.ndarray, np.ndarray]:
        """``(keys, actions)`` of each arm's library (zero for demonstrators)."""
        idx = np.atleast_1d(idx)
        keys, acts = self.library.kcount[idx].copy(), self.library.nact[idx].copy()
        sg = self.segments
        if sg is not None:
            seg = sg.gk[idx] > 0
            keys[seg], acts[seg] = sg.kcount[idx][seg], sg.nact[idx][seg]
        return keys, acts

    # --- the hot path ---------------------------------------------------------------
    def fold(
        self,
        t0: int,
        T: int,
        block: Block,
        active: np.ndarray,
        windows: np.ndarray,
        beh: np.ndarray,
        seen: np.ndarray,
        err: np.ndarray,
        last_actions: np.ndarray,
        imitators: np.ndarray,
        closing: int = 0,
    ) -> tuple[np.ndarray, tuple[np.ndarray, np.ndarray, np.ndarray]]:
        """Fold a block into the model's open windows of ``T`` ticks (``CultureModel._record``).

        Args:
            t0: The block's first tick.
            T: Ticks per window.
            block: What :meth:`run` returned.
            active: The agents with a mode, in order.
            windows: ``(N,)`` windows each agent records.
            beh: ``(N, T, n_max)`` the open windows' actions (written).
            seen: ``(N, T, n_max)`` what each agent saw of its model (written).
            err: ``(N, 4)`` the open windows' error sums (added to).
            last_actions: ``(N, n_max)`` the actions of the tick before ``t0``.
            imitators: The agents whose action codes are returned.
            closing: How many windows end inside the block (their boundaries were
                :class:`.contract.Bounds` of :meth:`run`).

        Returns:
            The imitators' action codes per tick, ``(B, len(imitators))``, and the windows
            that ended inside the block, in closing order: their actions ``(closing, T,
            n_max)`` and what they saw (the dtypes of ``beh`` and ``seen``) and their error
            sums ``(closing, 4)``.
        """
        a = self.arrays
        codes = np.empty((block.actions.shape[0], len(imitators)), np.int64)
        out = (
            np.empty((closing, *beh.shape[1:]), beh.dtype),
            np.empty((closing, *seen.shape[1:]), seen.dtype),
            np.empty((closing, 4)),
        )
        done = _fold_block(
            t0,
            T,
            block.actions,
            block.errors,
            active,
            a.start,
            windows,
            a.attend,
            last_actions,
            beh,
            seen,
            err,
            imitators,
            self.step,
            codes,
            *out,
        )
        if done != closing:
            raise RuntimeError(f"{done} windows ended inside the block, {closing} expected")
        return codes, out

    def _pack_scripts(self) -> None:
        a = self.arrays
        if all(map(operator.is_, self._script_refs, a.script)):
            return  # the scripts packed last time (a new script is a new object)
        refs = self._script_refs
        base_of, len_of = np.zeros(a.n_agents, np.int64), np.ones(a.n_agents, np.int64)
        parts, base = [], 0
        for i in range(a.n_agents):
            s = a.script[i]
            refs[i] = s
            if s is None:
                continue
            acts = np.asarray(s, dtype=np.int64).reshape(len(s), -1) // self.step
            parts.append(np.pad(acts, ((0, 0), (0, a.n_max - acts.shape[1]))))
            base_of[i] = base
            len_of[i] = len(acts)
            base += len(acts)
        pool = np.concatenate(parts) if parts else np.zeros((0, a.n_max), np.int64)
        self._scripts = (base_of, len_of, pool)

    def run(self, t0: int, t1: int, uniforms: np.ndarray, bounds: Bounds | None = None) -> Block:
        """Step all agents through ticks ``t0 .. t1 - 1`` (see ``ReferenceEngine.run``).

        ``bounds``: window boundaries to perform inside the block (:class:`.contract.Bounds`);
        the Block then reports the library sizes at them.
        """
        a = self.arrays
        n, nmax, b = a.n_agents, a.n_max, t1 - t0
        self._pack_scripts()
        if self._tabulated != len(self._emb_ids):  # a new embodiment since the last block
            self._tabulate()
        out = Block(
            np.empty((b, n, nmax), np.int64),
            np.empty((b, n, nmax), np.int64),
            np.empty((b, n, 2)),
            np.empty((b, n, 4)),
        )
        uniforms = np.ascontiguousarray(uniforms, dtype=np.float64)
        if uniforms.ndim != 2 or uniforms.shape[0] != b:
            uniforms = uniforms.reshape(b, -1)
        arms = Arms(
            np.ascontiguousarray(a.lengths),
            a.n_joints,
            a.mode,
            a.attend,
            a.start,
            a.u_offset,
            *self._scripts,
            a.noise,
            a.noise_offset,
        )
        if bounds is None:
            cx = self._no_crossings
        else:
            m = len(bounds.agent)
            cx = Crossings(
                np.asarray(bounds.tick, np.int64),
                np.asarray(bounds.agent, np.int64),
                np.asarray(bounds.reset, np.bool_),
                np.empty(m, np.int64),
                np.empty(m, np.int64),
            )
            out.keys, out.library_actions = cx.keys, cx.acts
        self._pool_room()
        ki, kf, ap = _run_block(
            t0,
            t1,
            uniforms,
            out.actions,
            out.states,
            out.tips,
            out.errors,
            arms,
            self.motion,
            self.settings,
            self.library,
            self.geometry,
            self._grown_segments(b),
            cx,
        )
        self.library = self.library._replace(ki=ki, kf=kf, ap=ap)
        return out

    def _pool_room(self) -> None:
        """Keep the library pools from growing inside a block, where growing copies them.

        Between blocks, the key segments are packed once the rows moved segments left are a
        quarter of those in use (the kernel packs only a full pool), and a pool three
        quarters full is reserved anew at twice its rows: only the rows in use are copied,
        and the rows above them cost no memory until written.
        """
        lib = self.library
        top = lib.top
        if top[0] > 0:
            _pack_keys(lib.ki, lib.kf, lib.kbase, lib.kcap, top)
        grown = {}
        for name, used in (("ki", top[0]), ("kf", top[0]), ("ap", top[1])):
            pool = getattr(lib, name)
            rows = max(2 * len(pool), 64) if 4 * used > 3 * len(pool) else len(pool)
            if name == "kf":  # as many rows as the key pool (fewer once _pose_columns widened it)
                rows = max(rows, len(grown.get("ki", lib.ki)))
            if rows > len(pool):
                new = np.zeros((rows, pool.shape[1]), pool.dtype)
                new[:used] = pool[:used]
                grown[name] = new
        if grown:
            self.library = lib._replace(**grown)

    def _tabulate(self) -> None:
        """The action distance table (:class:`Geometry`) of every embodiment met so far.

        Embodiments are numbered in the order they are met, so a new one adds rows after
        the others' and the keys' ``K_AIDX`` stay valid; a table outgrown keeps its poses
        for the keys made before.
        """
        embodiments = list(self._emb_ids)  # in id order (ids are given in insertion order)
        geo = self.geometry
        eoff, dtab, upose = _action_distances(embodiments, geo, self.max_table_rows)
        if not len(dtab):
            upose = geo.upose
        self.geometry = geo._replace(eoff=eoff, dtab=dtab, upose=upose)
        self._tabulated = len(embodiments)

    def _grown_segments(self, b: int) -> Segments | None:
        """The granularity state with room in its pools for whatever ``b`` ticks can add.

        An imitator decides at most once per segment start and once per window start, and
        each decision adds at most one key or one sequence.
        """
        sg = self.segments
        if sg is None:
            return None
        k = sg.gk[sg.gk > 0]
        need = int((b // k + b // max(1, int(sg.tpe[0])) + 2).sum())
        top = int(sg.top.max())
        if top + need > min(len(sg.ki), len(sg.sq)):
            rows = max(2 * (top + need), 64)
            grow = {
                f: np.concatenate([a, np.zeros((rows - len(a), *a.shape[1:]), a.dtype)])
                for f, a in (("ki", sg.ki), ("kf", sg.kf), ("sq", sg.sq))
            }
            self.segments = sg = sg._replace(**grow)
        return sg


def _correspondences(nmax: int) -> tuple[np.ndarray, np.ndarray]:
    """Joint correspondences ``corr_a[na, nb, q]``, ``corr_b[na, nb, q]`` up to ``nmax``."""
    corr_a = np.zeros((nmax + 1, nmax + 1, nmax), np.int64)
    corr_b = np.zeros((nmax + 1, nmax + 1, nmax), np.int64)
    for na in range(1, nmax + 1):
        for nbj in range(1, nmax + 1):
            ia, ib = corresponding_joints(na, nbj)
            corr_a[na, nbj, : len(ia)] = ia
            corr_b[na, nbj, : len(ib)] = ib
    return corr_a, corr_b


def _action_distances(
    embodiments: list[tuple[float, ...]], geo: Geometry, max_rows: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(eoff, dtab, upose)`` of :class:`Geometry` for ``embodiments`` (lengths, in id order).

    The table is made with numpy's elementwise operations, which are the kernel's
    (``_pose_into`` then ``_posed_distance``) in the same order, so each entry is the number
    the kernel would compute. Empty (no rows) beyond ``max_rows`` rows.
    """
    nj = np.array([len(x) for x in embodiments], np.int64)
    eoff = np.concatenate([[0], np.cumsum(3**nj)[:-1]]).astype(np.int64)
    rows = int((3**nj).sum())
    nmax = geo.corr_a.shape[2]
    if rows > max_rows:
        return eoff, np.zeros((0, 0)), np.zeros((0, 2 * nmax))
    n_angles = geo.cos.shape[0]
    upose = np.zeros((rows, 2 * nmax))
    poses = []  # (3**n, n, 2) joint ends of every unit action of each embodiment
    for e, lengths in enumerate(embodiments):
        codes = np.arange(3 ** len(lengths))
        k = np.zeros(len(codes), np.int64)
        x, y = np.zeros(len(codes)), np.zeros(len(codes))
        pose = np.empty((len(codes), len(lengths), 2))
        for q, length in enumerate(lengths):
            k = (k + (codes // 3**q) % 3 - 1) % n_angles
            x = x + length * geo.cos[k]
            y = y + length * geo.sin[k]
            pose[:, q, 0], pose[:, q, 1] = x, y
        poses.append(pose)
        upose[eoff[e] : eoff[e] + len(codes), : 2 * len(lengths)] = pose.reshape(len(codes), -1)
    dtab = np.empty((rows, rows))
    for e, (pa, na) in enumerate(zip(poses, nj, strict=True)):
        for f, (pb, nf) in enumerate(zip(poses, nj, strict=True)):
            total = np.zeros((len(pa), len(pb)))
            for q in range(min(na, nf)):
                ia = q if na == nf else geo.corr_a[na, nf, q]
                ib = q if na == nf else geo.corr_b[na, nf, q]
                dx = pa[:, None, ia, 0] - pb[None, :, ib, 0]
                dy = pa[:, None, ia, 1] - pb[None, :, ib, 1]
                total = total + np.sqrt(dx * dx + dy * dy)
            dtab[eoff[e] : eoff[e] + len(pa), eoff[f] : eoff[f] + len(pb)] = total / min(na, nf)
    return eoff, dtab, upose


def _segments(a: EngineArrays) -> Segments | None:
    """The granularity state (:class:`Segments`), ``None`` when no imitator reads segments."""
    n, nmax = a.n_agents, a.n_max
    gran = [None if s is None or s.granularity.is_default else s.granularity for s in a.settings]
    if all(g is None for g in gran):
        return None
    gk, gk2, gend = np.zeros(n, np.int64), np.zeros(n, np.int64), np.zeros(n, np.bool_)
    T = int(a.ticks_per_exposure)
    for i, g in enumerate(gran):
        if g is None:
            continue
        gk[i], gk2[i], gend[i] = g.model, g.imitator, g.match == "end"
        length = -(-min(g.model, T) * g.imitator // g.model)  # the first segment's answer
        nj = int(a.n_joints[i])
        if a.settings[i].generator == "exhaustive" and length > 1 and 3 ** (nj * length) > 3**12:
            raise ValueError(
                f"exhaustive sequences of {length} actions of {nj} joints: "
                f"{3 ** (nj * length)} candidates per segment is too many"
            )
    K, R2 = int(gk.max()), int(gk2.max())
    M = max(K, R2)
    return Segments(
        gk,
        gk2,
        gend,
        np.array([T], np.int64),
        np.zeros((n, K, nmax), np.int64),
        np.zeros((n, K, nmax), np.int64),
        np.zeros((n, K, 2)),
        np.zeros(1, np.int64),
        np.zeros((n, R2, nmax), np.int64),
        np.zeros((n, 4), np.int64),
        np.full((n, 4), np.nan),
        np.full(n, -1, np.int64),
        np.full(n, -1, np.int64),
        np.zeros(n, np.int64),
        np.zeros(n, np.int64),
        np.zeros(2, np.int64),
        np.zeros((0, S_FIXED + (2 * K + 1) * nmax), np.int64),
        np.zeros((0, 2 * K + 4 * K * nmax + 2 * nmax)),
        np.zeros((0, 1 + R2 * nmax), np.int64),
        np.zeros((11, M, nmax), np.int64),
        np.zeros((10, K, 2 * nmax)),
    )


def _mappings(a: EngineArrays):
    """``(cslot, creflect, cw, crow, cnrows)``: the imitators' correspondences as arrays.

    One slot per imitator whose ``alice.correspondence`` is not App. A's rule; for each joint
    count of a model it might watch, the row-normalised matrix, the compared rows and their
    count (shapes no model of the imitator has are left empty).
    """
    n, nmax = a.n_agents, a.n_max
    mapped = [
        i for i, s in enumerate(a.settings) if s is not None and not s.correspondence.is_clamp
    ]
    slots = max(1, len(mapped))
    cslot, creflect = np.full(n, -1, np.int64), np.zeros(n, np.bool_)
    cw = np.zeros((slots, nmax + 1, nmax, nmax))
    crow = np.zeros((slots, nmax + 1, nmax), np.int64)
    cnrows = np.ones((slots, nmax + 1), np.int64)
    for slot, i in enumerate(mapped):
        corr, n_i = a.settings[i].correspondence, int(a.n_joints[i])
        cslot[i], creflect[i] = slot, corr.reflect
        for n_m in range(1, nmax + 1):
            try:
                w = correspondence_matrix(corr, n_i, n_m)
            except ValueError:
                continue
            rows = np.flatnonzero(w.sum(axis=1) > 0)
            cw[slot, n_m, :n_i, :n_m] = w
            crow[slot, n_m, : len(rows)] = rows
            cnrows[slot, n_m] = max(1, len(rows))
    return cslot, creflect, cw, crow, cnrows

