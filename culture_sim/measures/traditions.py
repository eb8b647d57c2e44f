"""Which tradition each agent performs, exposure by exposure (the ``tradition`` column).

A *seeded tradition* is a demonstrator's behaviour; its label is the demonstrator's id (the
first demonstrator in agent order when several perform the same behaviour on the same arm).
An imitator *acquired* a seeded tradition in an exposure when its behaviour is that
tradition's, by one of two rules (``docs/measures.md``, "Diffusion"):

- same joint count: the share of ticks whose actions equal the tradition's, at the best
  cyclic shift, is at least ``acquired_identity`` (default 0.95);
- different joint counts: the Procrustes disparity of the two traces (each drawn on its own
  arm) is at most ``acquired_disparity`` (default 0.1).

When several seeded traditions qualify, the best score wins (highest identity, then lowest
disparity, then the first demonstrator). An imitator that acquired none gets an *emergent*
class label ``e1``, ``e2``, ...: behaviours agreeing up to a cyclic shift, or repeating the
same cycle seen at another phase, share a label; across joint counts a new class held by two
or more agents of the batch joins an existing one (among the most held) whose traces are
within :data:`~culture_sim.measures.metrics.TRADITION_THRESHOLD`. Labels
are handed out by one :class:`TraditionLabeller` per run, so a class keeps its label through
the run.

Everything is vectorised over the agents of a batch (one window-closing event of the model):
action codes, histograms, shifted comparisons, traces and Procrustes disparities are numpy
array operations; emergent classes are keyed by a polynomial hash of the smallest rotation
class (64 bits), so no Python loop runs per agent. The pieces are modules of their own: the
tick codes and identities in :mod:`~culture_sim.measures.tick_codes`, the traces and shape
disparities in :mod:`~culture_sim.measures.trace_shapes`, the emergent classes' keys and the
labels of the codes in :mod:`~culture_sim.measures.emergent`; this module labels a batch.

Typical use::

    labeller = TraditionLabeller([("demo", (20, 20, 20), actions)])
    labels, acquired = labeller.label(behaviours, n_joints, lengths)
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .emergent import TraditionNames, class_keys_of
from .metrics import TRADITION_THRESHOLD, cos_sin_by_degree
from .tick_codes import cyclic_identity, read_as_is, tick_codes_of, window_codes
from .trace_shapes import seed_disparities_nb, shape_disparities, standardise_many, traces_many

__all__ = [
    "ACQUIRED_IDENTITY",
    "ACQUIRED_DISPARITY",
    "STABLE_FOR",
    "TraditionLabeller",
    "tradition_labels",
    "traces_many",
    "cyclic_identity",
    "window_codes",
]

#: Default ``measures.acquired_identity``: share of equal ticks (best cyclic shift).
ACQUIRED_IDENTITY = 0.95
#: Default ``measures.acquired_disparity``: largest Procrustes disparity across joint counts.
ACQUIRED_DISPARITY = 0.1
#: Default ``measures.stable_for``: exposures a behaviour (or an agreement) must last.
STABLE_FOR = 3


class TraditionLabeller:
    """Tradition labels of a run, handed out so that a class keeps its label through the run.

    Args:
        seeds: The demonstrators, ``[(id, lengths, actions), ...]`` in agent order.
        acquired_identity: Share of equal ticks (best cyclic shift) for acquisition, same joint
            count.
        acquired_disparity: Largest Procrustes disparity for acquisition, other joint counts.
        threshold: Disparity below which emergent classes of different joint counts merge.
        step: Joint angle step in degrees.

    Attributes:
        seed_label: Per demonstrator (in the order given), its tradition's label.
        traditions: The seeded traditions' labels, in order of first demonstrator.
    """

    #: New emergent classes of one batch compared across joint counts (the most held).
    MAX_CANDIDATES = 256
    #: Known emergent classes they are compared with (the most held).
    MAX_POOL = 64

    def __init__(
        self,
        seeds: Sequence[tuple[str, Sequence[float], np.ndarray]] = (),
        *,
        acquired_identity: float = ACQUIRED_IDENTITY,
        acquired_disparity: float = ACQUIRED_DISPARITY,
        threshold: float = TRADITION_THRESHOLD,
        step: int = 10,
    ):
        self.acquired_identity = float(acquired_identity)
        self.acquired_disparity = float(acquired_disparity)
        self.threshold = float(threshold)
        self.step = int(step)
        self.seed_label: list[str] = []
        self.traditions: list[str] = []
        self._seed: list[tuple[str, tuple, np.ndarray]] = []  # one per distinct tradition
        seen: dict = {}
        for sid, lengths, actions in seeds:
            a = np.ascontiguousarray(actions, dtype=np.int64)
            key = (tuple(float(x) for x in lengths), a.shape, a.tobytes())
            if key not in seen:
                seen[key] = str(sid)
                self._seed.append((str(sid), key[0], a))
                self.traditions.append(str(sid))
            self.seed_label.append(seen[key])
        self._taken = set(self.traditions)
        #: Label of each code: the seeded traditions, then the emergent classes.
        self.names = TraditionNames(self.traditions)
        # class key -> code, as two arrays sorted by key (a dict entry and an int per class
        # were most of a large population's labeller: nearly every class has one holder)
        self._keys = np.zeros(0, dtype=np.uint64)
        self._codes = np.zeros(0, dtype=np.int64)
        # shared emergent classes compared across joint counts: joints, trace, still, code
        self._rep_joints: list[int] = []
        self._rep_std: list[np.ndarray] = []
        self._rep_still: list[bool] = []
        self._rep_codes: list[int] = []
        self._held = np.zeros(len(self.names), dtype=np.int64)  # agent-exposures per code
        self._n_emergent = 0
        self._seed_traces: tuple | None = None

    def _seed_std(self, P: int):
        if self._seed_traces is None or self._seed_traces[0] != P:
            if self._seed:
                nmax = max(len(lg) for _, lg, _ in self._seed)
                T = min(len(a) for _, _, a in self._seed)
                beh = np.zeros((len(self._seed), T, nmax), dtype=np.int64)
                L = np.zeros((len(self._seed), nmax))
                nj = np.array([len(lg) for _, lg, _ in self._seed])
                for k, (_, lg, a) in enumerate(self._seed):
                    beh[k, :, : a.shape[1]] = a[:T]
                    L[k, : len(lg)] = lg
                std, still = standardise_many(traces_many(beh, L, nj, self.step)[:, :P])
            else:
                std, still = np.zeros((0, P, 2)), np.zeros(0, bool)
            self._seed_traces = (P, std, still)
        return self._seed_traces[1], self._seed_traces[2]

    def label(
        self, behaviours: np.ndarray, n_joints: np.ndarray, lengths: np.ndarray
    ) -> tuple[list[str], np.ndarray]:
        """The tradition label and acquisition of each behaviour of one batch.

        Args:
            behaviours: ``(A, T, nmax)`` actions of the batch's agents in one exposure.
            n_joints: ``(A,)`` their joint counts.
            lengths: ``(A, nmax)`` their segment lengths during the exposure.

        Returns:
            ``(labels, acquired)``: a label per agent (a seeded tradition's or an emergent
            class's) and whether it acquired a seeded tradition.
        """
        codes, acquired = self.label_codes(behaviours, n_joints, lengths)
        names = self.names
        return names.take(codes.tolist()), acquired

    def label_codes(
        self,
        behaviours: np.ndarray,
        n_joints: np.ndarray,
        lengths: np.ndarray,
        tick_codes: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`label` as integer codes into :attr:`names` (seeded traditions first).

        ``tick_codes`` ``(A, T)``: the base-3 action codes of the behaviours over each arm's
        own joints (:func:`culture_sim.measures.metrics.action_codes`), when the caller has them.
        """
        # in their own dtype (a model's closed windows are int8): widened a chunk at a time
        beh = np.asarray(behaviours)
        nj = np.asarray(n_joints, dtype=np.int64)
        lengths = np.asarray(lengths, dtype=float)
        A = beh.shape[0]
        if A == 0:
            return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=bool)
        rows_of = {int(n): np.nonzero(nj == n)[0] for n in np.unique(nj)}
        if tick_codes is not None and nj.max() <= 39:
            codes_of = {n: np.asarray(tick_codes)[rows] for n, rows in rows_of.items()}
        else:
            codes_of = {n: tick_codes_of(beh[rows], n, self.step) for n, rows in rows_of.items()}
        best = self._seeded_by_identity(codes_of, rows_of, A, beh.shape[1])
        self._seeded_by_shape(best, beh, nj, lengths)
        acquired = best >= 0
        out = best.copy()  # seeded traditions have the codes 0 .. K-1
        rest = np.nonzero(~acquired)[0]
        if rest.size:
            keys = class_keys_of(rest, nj, rows_of, codes_of)
            out[rest] = self._emergent_codes(keys, beh[rest], nj[rest], lengths[rest])
        held = np.bincount(out, minlength=len(self.names))
        if len(held) > len(self._held):
            self._held = np.concatenate([self._held, np.zeros(len(held) - len(self._held), int)])
        self._held[: len(held)] += held
        return out, acquired

    def _seeded_by_identity(self, codes_of: dict, rows_of: dict, A: int, T: int) -> np.ndarray:
        """``(A,)`` the seeded tradition each agent acquired of its own joint count (-1: none).

        The highest identity wins, then the first tradition.
        """
        best_id = np.full(A, -1.0)  # best identity so far
        best = np.full(A, -1, dtype=np.int64)
        for k, (_, slen, sact) in enumerate(self._seed):
            sn = len(slen)
            if sn in rows_of and len(sact) == T:
                ref = tick_codes_of(sact[None], sn, self.step)[0]
                score = cyclic_identity(codes_of[sn], ref)
                rows = rows_of[sn]
                ok = (score >= self.acquired_identity) & (score > best_id[rows])
                best_id[rows[ok]] = score[ok]
                best[rows[ok]] = k
        return best

    def _seeded_by_shape(self, best: np.ndarray, beh, nj, lengths) -> None:
        """The seeded traditions of other joint counts acquired by shape (``best`` is written).

        For the agents no seed of their own count took; the lowest disparity wins, then the
        first tradition.
        """
        seed_joints = np.array([len(slen) for _, slen, _ in self._seed], dtype=np.int64)
        cand = np.nonzero((best < 0) & (nj[:, None] != seed_joints[None, :]).any(axis=1))[0]
        if not cand.size:
            return
        P = beh.shape[1] + 1
        sstd, sstill = self._seed_std(P)
        if sstd.shape[1] != P:
            return
        c, s_ = cos_sin_by_degree(self.step)
        d = seed_disparities_nb(  # (len(cand), K); the batch read as it is
            read_as_is(beh),
            np.ascontiguousarray(lengths, dtype=float),
            np.ascontiguousarray(nj, dtype=np.int64),
            cand,
            c,
            s_,
            np.ascontiguousarray(sstd),
            sstill,
        )
        best_disp = np.full(len(cand), np.inf)  # best disparity so far
        for k in range(len(self._seed)):
            other = nj[cand] != seed_joints[k]
            ok = other & (d[:, k] <= self.acquired_disparity) & (d[:, k] < best_disp)
            best_disp[ok] = d[ok, k]
            best[cand[ok]] = k

    def _new_names(self, count: int) -> list[int]:
        """``count`` new emergent codes (their labels ``e<k>`` skip demonstrator ids)."""
        start = len(self.names)
        for _ in range(count):
            while True:
                self._n_emergent += 1
                name = f"e{self._n_emergent}"
                if name not in self._taken:
                    break
            self.names.append_emergent(self._n_emergent)
        return list(range(start, start + count))

    def _emergent_codes(self, keys, beh, nj, lengths) -> np.ndarray:
        """Codes of behaviours that acquired no seeded tradition, from their class keys."""
        at = np.searchsorted(self._keys, keys)
        got = np.full(len(keys), -1, dtype=np.int64)
        known = at < len(self._keys)
        known[known] = self._keys[at[known]] == keys[known]
        got[known] = self._codes[at[known]]
        new = np.nonzero(got < 0)[0]
        if not new.size:
            return got
        uniq, first, inv, held = np.unique(
            keys[new], return_index=True, return_inverse=True, return_counts=True
        )
        order = np.argsort(first, kind="stable")  # new classes in order of first holder
        codes = np.empty(len(uniq), dtype=np.int64)
        # Across joint counts a new class joins an existing one of the same shape. To keep
        # this linear in the population, only classes shared in this batch (>= 2 holders,
        # the MAX_CANDIDATES most held) are compared, with the MAX_POOL most held classes
        # known (and those registered before them in this batch); other new classes are new.
        shared = np.zeros(len(uniq), dtype=bool)
        if len(set(self._rep_joints) | set(nj.tolist())) > 1:
            many = np.nonzero(held >= 2)[0]
            shared[many[np.argsort(-held[many], kind="stable")][: self.MAX_CANDIDATES]] = True
        if shared.any():
            joining = order[shared[order]]
            reps = new[first[joining]]
            codes[joining] = self._join_classes(beh[reps], nj[reps], lengths[reps])
        plain = order[~shared[order]]
        codes[plain] = self._new_names(len(plain))
        where = np.searchsorted(self._keys, uniq)  # uniq: sorted, none of them known
        self._keys = np.insert(self._keys, where, uniq)
        self._codes = np.insert(self._codes, where, codes)
        got[new] = codes[inv.ravel()]
        return got

    def _join_classes(self, beh, nj, lengths) -> list[int]:
        """The codes of new classes shared across joint counts, one behaviour each, in order.

        Each joins the first known class (of the most held, of another joint count) whose
        trace is within ``threshold``, or is a new class the next ones are compared with.
        """
        std, still = standardise_many(traces_many(beh, lengths, nj, self.step))
        pool = sorted(range(len(self._rep_codes)), key=lambda r: -self._held[self._rep_codes[r]])
        pool = pool[: self.MAX_POOL]
        codes = []
        for j, n in enumerate(nj.tolist()):
            others = [
                r
                for r in pool
                if self._rep_joints[r] != n and self._rep_std[r].shape == std[j].shape
            ]
            code = None
            if others:
                d = shape_disparities(
                    std[j : j + 1],
                    still[j : j + 1],
                    np.array([self._rep_std[r] for r in others]),
                    np.array([self._rep_still[r] for r in others]),
                )[0]
                hit = np.nonzero(d < self.threshold)[0]
                if hit.size:
                    code = self._rep_codes[others[int(hit[0])]]
            if code is None:
                code = self._new_names(1)[0]
                self._rep_joints.append(n)
                self._rep_std.append(std[j])
                self._rep_still.append(bool(still[j]))
                self._rep_codes.append(code)
                pool.append(len(self._rep_codes) - 1)
            codes.append(code)
        return codes


def tradition_labels(
    behaviours: Sequence[tuple[Sequence[float], np.ndarray]],
    seeds: Sequence[tuple[str, Sequence[float], np.ndarray]] = (),
    **settings,
) -> tuple[list[str], list[bool]]:
    """Tradition labels of a list of ``(lengths, actions)`` behaviours of one exposure.

    A convenience over :class:`TraditionLabeller` (a fresh one: emergent labels start at
    ``e1``). ``settings`` are its keyword arguments.

    Examples:
        >>> a = np.array([[10, 0, 0], [0, 10, 0], [0, 0, 10]] * 4)
        >>> arm = (20, 20, 20)
        >>> labels, got = tradition_labels([(arm, np.roll(a, 1, axis=0)), (arm, a[::-1])],
        ...                                seeds=[("demo", arm, a)])
        >>> labels, got
        (['demo', 'e1'], [True, False])
    """
    if not behaviours:
        return [], []
    nmax = max(len(lg) for lg, _ in behaviours)
    T = max(len(a) for _, a in behaviours)
    beh = np.zeros((len(behaviours), T, nmax), dtype=np.int64)
    L = np.zeros((len(behaviours), nmax))
    nj = np.array([len(lg) for lg, _ in behaviours], dtype=np.int64)
    for k, (lg, a) in enumerate(behaviours):
        a = np.asarray(a, dtype=np.int64)
        beh[k, : len(a), : a.shape[1]] = a
        L[k, : len(lg)] = lg
    labels, acquired = TraditionLabeller(seeds, **settings).label(beh, nj, L)
    return labels, acquired.tolist()
