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

The arrays are made from the model's by :mod:`.fast_arrays`. numba is imported with this
module, which the model imports only when it builds a fast engine;
``import culture_sim`` does not load it. Kernels are compiled once and cached on disk
(``cache=True``).
"""

from __future__ import annotations

import operator

import numpy as np

from ..alice.library import pose, posed_distance
from ..rabit.arm import angle_table
from .contract import (
    Block,
    Bounds,
    EngineArrays,
    WindowBuffers,
)
from .fast_arrays import (
    action_distances,
    empty_geometry,
    key_columns,
    resting_motion,
    segment_state,
    settings_arrays,
)
from .kernels.block import fold_block, run_block
from .kernels.geometry import repose_own
from .kernels.known import learn_known, learn_known_segments
from .kernels.layout import (
    Arms,
    Crossings,
    Library,
    Recorders,
    Segments,
    Windows,
)
from .kernels.library import pack_keys
from .kernels.segments import repose_segment_keys

__all__ = ["FastEngine"]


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
        self.step = int(a.step)
        self._cos_list, self._sin_list = angle_table(self.step)
        self.geometry = empty_geometry(self._cos_list, self._sin_list, self.step, a.n_max)
        self._tabulated = 0  # embodiments in the action distance table
        self.settings = settings_arrays(a)
        self.motion = resting_motion(a.n_agents, a.n_max, int(self.settings.hlen.max(initial=0)))
        # embodiment ids, and whether the action distance table will hold the first ones
        self._emb_ids: dict[tuple[float, ...], int] = {}
        self._own_span_cache: dict[tuple[float, ...], float] = {}
        self._refresh_embodiment(range(a.n_agents))
        tabulated = sum(3 ** len(x) for x in self._emb_ids) <= self.max_table_rows
        self.library = self._library(tabulated)
        self.segments = segment_state(a)
        # scripts, packed on demand
        self._script_refs: list = [None] * a.n_agents
        self._scripts = (
            np.zeros(a.n_agents, np.int64),
            np.ones(a.n_agents, np.int64),
            np.zeros((0, a.n_max), np.int64),
        )
        none = np.zeros(0, np.int64)
        self._no_crossings = Crossings(none, none, np.zeros(0, np.bool_), none, none)
        if a.known is not None and any(k is not None for k in a.known):
            self._learn_known()

    def _library(self, tabulated: bool) -> Library:
        """Empty libraries whose key rows hold what some imitator uses (``key_columns``).

        The pools are reserved at once for what a population's libraries usually reach:
        numpy's zeros of a large array are pages the system maps when first written, so the
        rows never used cost no memory, and the kernel seldom has to grow a pool (a copy:
        the old and the new pool at once, the new one written in full).
        """
        a = self.arrays
        n = a.n_agents
        imitating = np.array([s is not None for s in a.settings], bool)
        ioff, foff, n_icols, n_fcols = key_columns(self.settings, imitating, a.n_max, tabulated)
        keys = self.key_rows_reserved * int(imitating.sum())
        actions = self.action_rows_reserved * int(imitating.sum())
        return Library(
            np.zeros(n, np.int64),
            np.zeros(n, np.int64),
            np.zeros(n, np.int64),
            np.zeros(n, np.int64),
            np.zeros(2, np.int64),
            ioff,
            foff,
            np.zeros((keys, n_icols), np.int32),
            np.zeros((keys, n_fcols)),
            np.zeros((actions, a.n_max), np.int8),
        )

    def _learn_known(self) -> None:
        """The libraries that start knowing a behaviour (``Imitator.learn_known``)."""
        a = self.arrays
        which = [i for i, k in enumerate(a.known) if k is not None and a.settings[i] is not None]
        if not which:
            return
        self._tabulate()  # the keys' rows of the action distance table
        sg = self.segments
        for segmenting in (False, True):
            idx = [i for i in which if (sg is not None and sg.gk[i] > 0) == segmenting]
            if not idx:
                continue
            for i in idx:
                g = a.settings[i].granularity
                if g.model != g.imitator:
                    raise ValueError(
                        "a known behaviour needs granularity model == imitator "
                        f"(got {g.model} and {g.imitator})"
                    )
            T = max(len(a.known[i]) for i in idx)
            acts = np.zeros((len(idx), T, a.n_max), np.int64)
            for k, i in enumerate(idx):
                known = np.asarray(a.known[i], np.int64) // self.step
                acts[k, : len(known), : known.shape[1]] = known
            idx = np.array(idx, np.int64)
            lengths = np.ascontiguousarray(a.lengths)
            if segmenting:
                sg = self._grown_segments(T)
                learn_known_segments(
                    idx, acts, lengths, a.n_joints, self.settings, self.geometry, sg
                )
            else:
                ki, kf, ap = learn_known(
                    idx, acts, lengths, a.n_joints, self.settings, self.library, self.geometry
                )
                self.library = self.library._replace(ki=ki, kf=kf, ap=ap)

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
                    repose_own(
                        a.lengths, int(i), int(a.n_joints[i]), self.library, geo.cos, geo.sin
                    )
        if sg is not None:
            for i in idx:
                if sg.gk[i] > 0 and self.settings.proprio[i]:
                    repose_segment_keys(a.lengths, int(i), int(a.n_joints[i]), sg, geo.cos, geo.sin)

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
        block: Block,
        active: np.ndarray,
        windows: np.ndarray,
        open_windows: WindowBuffers,
        imitators: np.ndarray,
        closing: int = 0,
    ) -> tuple[np.ndarray, tuple[np.ndarray, np.ndarray, np.ndarray]]:
        """Fold a block into the model's open windows (``OpenWindows.fold``).

        Args:
            t0: The block's first tick.
            block: What :meth:`run` returned.
            active: The agents with a mode, in order.
            windows: ``(N,)`` windows each agent records.
            open_windows: The windows' buffers (:class:`.contract.WindowBuffers`).
            imitators: The agents whose action codes are returned.
            closing: How many windows end inside the block (their boundaries were
                :class:`.contract.Bounds` of :meth:`run`).

        Returns:
            The imitators' action codes per tick, ``(B, len(imitators))``, and the windows
            that ended inside the block, in closing order: their actions ``(closing, T,
            n_max)`` and what they saw (the dtypes of ``beh`` and ``seen``) and their error
            sums ``(closing, 4)``.
        """
        a, buf = self.arrays, open_windows
        codes = np.empty((block.actions.shape[0], len(imitators)), np.int64)
        out = _closed_windows(buf, closing)
        rec = Recorders(active, a.start, windows, a.attend, imitators)
        done = fold_block(
            t0,
            buf.beh.shape[1],
            self.step,
            block.actions,
            block.errors,
            buf.last_actions,
            rec,
            Windows(buf.beh, buf.seen, buf.err),
            Windows(*out),
            codes,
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
        cx = self._crossings(bounds)
        if bounds is not None:
            out.keys, out.library_actions = cx.keys, cx.acts
        self._pool_room()
        ki, kf, ap = run_block(
            (t0, t1),
            uniforms,
            (out.actions, out.states, out.tips, out.errors),
            self._arms(),
            self.motion,
            self.settings,
            self.library,
            self.geometry,
            self._grown_segments(b),
            cx,
        )
        self.library = self.library._replace(ki=ki, kf=kf, ap=ap)
        return out

    def _arms(self) -> Arms:
        """The arms as the kernel reads them: the model's control arrays and the scripts."""
        a = self.arrays
        return Arms(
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

    def _crossings(self, bounds: Bounds | None) -> Crossings:
        """The window boundaries the kernel performs, with room for the library sizes at them."""
        if bounds is None:
            return self._no_crossings
        m = len(bounds.agent)
        return Crossings(
            np.asarray(bounds.tick, np.int64),
            np.asarray(bounds.agent, np.int64),
            np.asarray(bounds.reset, np.bool_),
            np.empty(m, np.int64),
            np.empty(m, np.int64),
        )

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
            pack_keys(lib.ki, lib.kf, lib.kbase, lib.kcap, top)
        grown = {}
        for name, used in (("ki", top[0]), ("kf", top[0]), ("ap", top[1])):
            pool = getattr(lib, name)
            rows = max(2 * len(pool), 64) if 4 * used > 3 * len(pool) else len(pool)
            if name == "kf":  # as many rows as the key pool (fewer once pose_columns widened it)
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
        eoff, dtab, upose = action_distances(embodiments, geo, self.max_table_rows)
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


def _closed_windows(buf: WindowBuffers, closing: int) -> tuple:
    """The arrays :meth:`FastEngine.fold` fills with the ``closing`` windows that end.

    Their actions and what they saw (of the dtypes of ``buf.beh`` and ``buf.seen``) and their
    error sums ``(closing, 4)``.
    """
    return (
        np.empty((closing, *buf.beh.shape[1:]), buf.beh.dtype),
        np.empty((closing, *buf.seen.shape[1:]), buf.seen.dtype),
        np.empty((closing, 4)),
    )
