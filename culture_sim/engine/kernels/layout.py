"""The compiled engine's data layout.

The NamedTuples a kernel reads and writes, and the columns of its key pools.
"""

from __future__ import annotations

from typing import NamedTuple

import numba as nb
import numpy as np

# Integer columns of a key row (ki); the joint-wise columns follow at offsets held in `ioff`.
# K_AIDX: the model's action as a row of the action distance table (Geometry.dtab), -1: none.
K_EMB, K_NJ, K_ABASE, K_ACOUNT, K_ACAP, K_AIDX = 0, 1, 2, 3, 4, 5


K_FIXED = 6


# `foff`'s action pose column while no key has needed one: every key's model action had a
# row of the action distance table, whose pose (Geometry.upose) stands for it. The first key
# without one adds the columns (pose_columns).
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
    embodiment as a model, the second as the one compared with it (``distance_between_poses``'s
    ``a`` and ``b``). Row ``eoff[e] + code`` is embodiment ``e``'s action of that
    :func:`unit_code`. The action term of a loose lookup and of scoring reads it instead
    of posing and measuring (the same operations, done once); ``(0, 0)`` when the table
    would be too large (:attr:`FastEngine.max_table_rows`).

    ``upose[r]`` is the pose of the unit action of row ``r`` (``pose_into``'s numbers): what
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
    scr_i: np.ndarray  # (11, max(K, R2), nmax) int scratch (see segment_decide)
    scr_f: np.ndarray  # (10, K, 2 nmax) float scratch


class Crossings(NamedTuple):
    """Window boundaries inside a block (:class:`.contract.Bounds`) and what they report."""

    tick: np.ndarray  # (M,) ticks relative to the block's first, non-decreasing
    agent: np.ndarray  # (M,)
    reset: np.ndarray  # (M,) bool: restart outstretched
    keys: np.ndarray  # (M,) out: library keys before the boundary tick
    acts: np.ndarray  # (M,) out: library actions


class Windows(NamedTuple):
    """Recorded windows of ``T`` ticks (``CultureModel._record``)."""

    beh: np.ndarray  # (W, T, nmax) the executed actions
    seen: np.ndarray  # (W, T, nmax) what was seen of the model
    err: np.ndarray  # (W, 4) the error sums


class Recorders(NamedTuple):
    """Who records what while a block is folded into the open windows."""

    active: np.ndarray  # the agents with a mode, in order
    start: np.ndarray  # (N,) each agent's first tick
    windows: np.ndarray  # (N,) windows each records
    attend: np.ndarray  # (N,) its model (-1: none)
    imitators: np.ndarray  # the agents whose action codes are wanted


# Integer columns of a segment key row; the percepts' actions, states and the own state follow.
S_EMB, S_NJ, S_R, S_NEXT, S_FIRST, S_LAST, S_COUNT = 0, 1, 2, 3, 4, 5, 6


S_FIXED = 7


# --- small kernels -----------------------------------------------------------------------
#: Compiles a function without numba's reference counting (``_nrt=False``), for the parts of a
#: step that allocate nothing. Every array an inlined helper receives is a new reference,
#: counted up and down with atomic operations at each call: in the kernel's loops over keys and
#: candidates that cost about as much as the arithmetic. A function compiled this way is called
#: (not inlined) and neither it nor the helpers inlined into it count references. A call still
#: passes its arguments word by word (an array is several words, a NamedTuple all its arrays,
#: whether the kernel reads them or not), so a kernel called at every step takes the arrays
#: it reads grouped in small tuples, and a whole NamedTuple only where it reads most of it.
uncounted = nb.njit(cache=True, _nrt=False)
