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
class (64 bits), so no Python loop runs per agent.

Typical use::

    labeller = TraditionLabeller([("demo", (20, 20, 20), actions)])
    labels, acquired = labeller.label(behaviours, n_joints, lengths)
"""

from __future__ import annotations

from collections.abc import Sequence

import numba
import numpy as np

from .acquisitions import phase_identity
from .metrics import TRADITION_THRESHOLD, cos_sin_by_degree, disparity_many, trace_into, traces_nb
from .periods import period_linear

__all__ = [
    "ACQUIRED_IDENTITY",
    "ACQUIRED_DISPARITY",
    "STABLE_FOR",
    "TraditionLabeller",
    "tradition_labels",
    "traces_many",
    "cyclic_identity",
]

#: Default ``measures.acquired_identity``: share of equal ticks (best cyclic shift).
ACQUIRED_IDENTITY = 0.95
#: Default ``measures.acquired_disparity``: largest Procrustes disparity across joint counts.
ACQUIRED_DISPARITY = 0.1
#: Default ``measures.stable_for``: exposures a behaviour (or an agreement) must last.
STABLE_FOR = 3

_M1 = 2_147_483_629  # a prime below 2^31: codes of arms beyond 39 joints are reduced by it
#: The action types the compiled passes read as they are (a model's windows are int8, or
#: int16 for a step over 127): numba makes them for each type, widening each action it reads.
_READ_AS_IS = (np.dtype(np.int8), np.dtype(np.int16), np.dtype(np.int64))
_BASE = np.uint64(0x9E3779B97F4A7C15)  # odd 64-bit multiplier of the rotation hashes


def _tick_codes(beh: np.ndarray, n_joints: int, step: int) -> np.ndarray:
    """One integer per tick of ``beh`` ``(A, T, >= n_joints)``: equal iff the actions are equal.

    Base-3 digits of the joint changes; beyond 39 joints (3^40 > 2^63) the codes are reduced
    modulo a prime, so equal codes then mean equal actions up to a negligible collision chance.
    """
    digits = beh[:, :, :n_joints] // step + 1
    if n_joints <= 39:
        w = 3 ** np.arange(n_joints, dtype=np.int64)
        return digits @ w
    w = np.array([pow(3, q, _M1) for q in range(n_joints)], dtype=np.int64)
    out = np.zeros(digits.shape[:2], dtype=np.int64)
    for q in range(n_joints):  # mod after every term: no overflow
        out = (out + digits[:, :, q] * w[q]) % _M1
    return out


def cyclic_identity(codes: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """Share of equal ticks between each row of ``codes`` and ``ref``, at the best cyclic shift.

    Args:
        codes: ``(A, T)`` tick codes.
        ref: ``(T,)`` tick codes of the reference behaviour.

    Returns:
        ``(A,)`` shares in ``[0, 1]`` (:func:`~culture_sim.measures.acquisitions.phase_identity`
        against the one reference).

    Examples:
        >>> a = np.array([1, 2, 3, 4])
        >>> cyclic_identity(np.array([np.roll(a, 1), [1, 2, 0, 0]]), a).tolist()
        [1.0, 0.5]
    """
    codes = np.asarray(codes, dtype=np.int64)
    if not codes.shape[1]:
        return np.zeros(len(codes))
    return phase_identity(codes, [np.asarray(ref, dtype=np.int64)], np.zeros(len(codes), np.int64))


def _as_is(beh: np.ndarray) -> np.ndarray:
    """``beh`` for a compiled pass: as it is when of :data:`_READ_AS_IS`, else as int64."""
    return np.ascontiguousarray(beh, dtype=None if beh.dtype in _READ_AS_IS else np.int64)


def traces_many(
    beh: np.ndarray, lengths: np.ndarray, n_joints: np.ndarray, step: int = 10
) -> np.ndarray:
    """Tip traces of many behaviours at once: :func:`culture_sim.measures.metrics.trace` per row.

    Args:
        beh: ``(A, T, nmax)`` actions (columns beyond an arm's joints are ignored).
        lengths: ``(A, nmax)`` segment lengths.
        n_joints: ``(A,)`` joint counts.
        step: Joint angle step in degrees.

    Returns:
        ``(A, T + 1, 2)`` tip positions, start point included.

    Examples:
        >>> from culture_sim.measures import trace
        >>> b = np.array([[[10, 0, 0], [0, 10, 0]]])
        >>> bool(np.allclose(traces_many(b, np.array([[20., 20, 20]]), np.array([3]))[0],
        ...                  trace((20, 20, 20), b[0])))
        True
    """
    c, s = cos_sin_by_degree(int(step))
    nj = np.ascontiguousarray(n_joints, dtype=np.int64)
    return traces_nb(
        np.ascontiguousarray(lengths, dtype=float),
        _as_is(beh),
        nj,
        np.full(len(nj), beh.shape[1], dtype=np.int64),
        c,
        s,
    )


@numba.njit(cache=True)
def _seed_disparity_nb(beh, lengths, n_joints, rows, cos_d, sin_d, seed_std, seed_still):
    # pragma: no cover - compiled
    # per agent of rows: its trace (as traces_many), standardised (as _standardise_many), and
    # the closed-form Procrustes disparity to each standardised seed trace (as _disparities)
    A, T, nmax = beh.shape
    K, P = seed_std.shape[0], seed_std.shape[1]
    out = np.empty((rows.shape[0], K))
    tr = np.empty((T + 1, 2))
    state = np.zeros(nmax, dtype=np.int64)
    for r in range(rows.shape[0]):
        a = rows[r]
        n = n_joints[a]
        trace_into(lengths[a, :n], beh[a, :, :n], cos_d, sin_d, state, tr)
        mx = 0.0
        my = 0.0
        scale = 1.0
        for t in range(P):
            mx += tr[t, 0]
            my += tr[t, 1]
            scale = max(scale, abs(tr[t, 0]), abs(tr[t, 1]))
        mx /= P
        my /= P
        norm = 0.0
        for t in range(P):
            norm += (tr[t, 0] - mx) ** 2 + (tr[t, 1] - my) ** 2
        norm = np.sqrt(norm)
        still = norm <= 1e-9 * scale
        for k in range(K):
            if still or seed_still[k]:
                out[r, k] = 0.0 if (still and seed_still[k]) else 1.0
                continue
            m00 = 0.0
            m01 = 0.0
            m10 = 0.0
            m11 = 0.0
            for t in range(P):
                ax = (tr[t, 0] - mx) / norm
                ay = (tr[t, 1] - my) / norm
                m00 += ax * seed_std[k, t, 0]
                m01 += ax * seed_std[k, t, 1]
                m10 += ay * seed_std[k, t, 0]
                m11 += ay * seed_std[k, t, 1]
            d = 1.0 - (m00 * m00 + m01 * m01 + m10 * m10 + m11 * m11)
            d -= 2.0 * abs(m00 * m11 - m01 * m10)
            out[r, k] = min(1.0, max(0.0, d))
    return out


def _standardise_many(tr: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Centred traces of unit norm ``(A, P, 2)`` and whether each is a still arm (no shape)."""
    c = tr - tr.mean(axis=1, keepdims=True)
    norm = np.sqrt((c * c).sum(axis=(1, 2)))
    scale = np.maximum(1.0, np.abs(tr).max(axis=(1, 2)))
    still = norm <= 1e-9 * scale
    return np.where(still[:, None, None], 0.0, c / np.where(still, 1.0, norm)[:, None, None]), still


def _disparities(sa, still_a, sb, still_b) -> np.ndarray:
    """``(g, h)`` closed-form Procrustes disparities with the still-arm conventions."""
    d = disparity_many(sa, sb)
    a, b = still_a[:, None], still_b[None, :]
    return np.where(a & b, 0.0, np.where(a | b, 1.0, d))


@numba.njit(cache=True)
def _class_keys_nb(codes, base):  # pragma: no cover - compiled
    # per row: the minimal period p (<= T // 2, else T) and the smallest polynomial hash
    # (modulo 2^64, by unsigned wrap-around) over the rotations of its first p codes
    A, T = codes.shape
    periods = np.empty(A, dtype=np.int64)
    hashes = np.empty(A, dtype=np.uint64)
    for a in range(A):
        p = period_linear(codes[a])  # O(T), also for rows without a period
        if 2 * p > T:
            p = T
        periods[a] = p
        bp = np.uint64(1)
        for _ in range(p):
            bp = bp * base
        h = np.uint64(0)
        for t in range(p):
            h = h * base + np.uint64(codes[a, t] + 1)
        best = h
        for k in range(1, p):
            # rotate by one: the code leaving the front comes back at the end
            c = np.uint64(codes[a, k - 1] + 1)
            h = h * base + c - c * bp
            if h < best:
                best = h
        hashes[a] = best
    return periods, hashes


def _class_keys_of(rest: np.ndarray, nj: np.ndarray, rows_of: dict, codes_of: dict) -> np.ndarray:
    """The class keys (:func:`_class_keys`) of agents ``rest`` of a batch.

    From the tick codes ``codes_of[n]`` of the agents ``rows_of[n]`` of each joint count ``n``.
    """
    keys = np.empty(rest.size, dtype=np.uint64)
    position = np.empty(len(nj), dtype=np.int64)
    for rows in rows_of.values():
        position[rows] = np.arange(rows.size)
    for n in np.unique(nj[rest]).tolist():
        mine = np.nonzero(nj[rest] == n)[0]
        keys[mine] = _class_keys(codes_of[n][position[rest[mine]]], n)
    return keys


def _class_keys(codes: np.ndarray, n_joints: int) -> np.ndarray:
    """A 64-bit key per row, equal for behaviours equal up to a cyclic shift or sharing a cycle.

    A behaviour whose minimal period ``p`` shows at least twice (``2 p <= T``) is keyed by its
    cycle (the first ``p`` ticks, up to rotation), so two windows cut at different phases of one
    cycle agree (as :func:`~.fidelity.cycle_key`); any other by all its ticks up to
    rotation (:func:`~.fidelity.cyclic_key`). The key mixes the rotation hash with
    ``p`` and the joint count.
    """
    A, T = codes.shape
    if T == 0:
        return np.full(A, np.uint64(n_joints), dtype=np.uint64)
    periods, hashes = _class_keys_nb(np.ascontiguousarray(codes, dtype=np.int64), _BASE)
    with np.errstate(over="ignore"):
        return (
            hashes * _BASE + periods.astype(np.uint64) * np.uint64(1_000_003) + np.uint64(n_joints)
        )


class _Names(Sequence):
    """The label of each tradition code: the seeded traditions' ids, then ``e<k>``.

    An emergent label is made when it is read, from its number (one int per class, not a
    text: a large population has about one emergent class per arm).
    """

    def __init__(self, seeded: Sequence[str]):
        self._seeded = list(seeded)
        self._numbers = np.zeros(16, dtype=np.int64)
        self._count = 0

    def append_emergent(self, number: int) -> None:
        """Give the next code the label ``e<number>``."""
        if self._count == len(self._numbers):
            self._numbers = np.concatenate([self._numbers, np.zeros_like(self._numbers)])
        self._numbers[self._count] = number
        self._count += 1

    def __len__(self) -> int:
        return len(self._seeded) + self._count

    def __getitem__(self, code):
        if isinstance(code, slice):
            return [self[k] for k in range(len(self))[code]]
        k = len(self._seeded)
        if code < 0:
            code += len(self)
        if code < k:
            return self._seeded[code]
        if code >= len(self):
            raise IndexError(code)
        return f"e{self._numbers[code - k]}"

    def take(self, codes) -> list:
        """The labels of ``codes`` (ints), ``None`` for a negative code."""
        seeded, k, numbers = self._seeded, len(self._seeded), self._numbers[: self._count].tolist()
        return [None if c < 0 else seeded[c] if c < k else f"e{numbers[c - k]}" for c in codes]

    def __eq__(self, other):
        return list(self) == list(other) if isinstance(other, Sequence) else NotImplemented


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
        self.names = _Names(self.traditions)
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
                std, still = _standardise_many(traces_many(beh, L, nj, self.step)[:, :P])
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
            codes_of = {n: _tick_codes(beh[rows], n, self.step) for n, rows in rows_of.items()}
        best = self._seeded_by_identity(codes_of, rows_of, A, beh.shape[1])
        self._seeded_by_shape(best, beh, nj, lengths)
        acquired = best >= 0
        out = best.copy()  # seeded traditions have the codes 0 .. K-1
        rest = np.nonzero(~acquired)[0]
        if rest.size:
            keys = _class_keys_of(rest, nj, rows_of, codes_of)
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
                ref = _tick_codes(sact[None], sn, self.step)[0]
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
        d = _seed_disparity_nb(  # (len(cand), K); the batch read as it is
            _as_is(beh),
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
        std, still = _standardise_many(traces_many(beh, lengths, nj, self.step))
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
                d = _disparities(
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


@numba.njit(cache=True)
def _window_codes_nb(beh, nj, step):  # pragma: no cover - compiled
    # each row's tick codes, and its distinct codes counted in a small hash table (open
    # addressing, the slots a row used cleared after it; an empty row counts 1)
    A, T, nmax = beh.shape
    codes = np.empty((A, T), dtype=np.int64)
    distinct = np.empty(A, dtype=np.int64)
    size = 1
    while size < 2 * T:
        size *= 2
    keys = np.empty(size, dtype=np.int64)
    used = np.zeros(size, dtype=np.bool_)
    slots = np.empty(T, dtype=np.int64)
    for a in range(A):
        k = 0
        for t in range(T):
            c = 0
            w = 1
            for q in range(nj[a]):  # int64 wraps beyond 39 joints, as numpy's powers do
                c += (beh[a, t, q] // step + 1) * w
                w *= 3
            codes[a, t] = c
            i = np.int64((np.uint64(c) * _BASE) >> np.uint64(40)) & (size - 1)
            while used[i] and keys[i] != c:
                i = (i + 1) & (size - 1)
            if not used[i]:
                used[i], keys[i], slots[k] = True, c, i
                k += 1
        for j in range(k):
            used[slots[j]] = False
        distinct[a] = max(k, 1)
    return codes, distinct


def window_codes(beh: np.ndarray, nj: np.ndarray, step: int) -> tuple[np.ndarray, np.ndarray]:
    """Each window's tick codes and its number of distinct actions, in one compiled pass.

    Args:
        beh: ``(A, T, nmax)`` integer actions in degrees (columns beyond a row's joints
            ignored); int8, int16 and int64 are read without a copy.
        nj: ``(A,)`` each row's joint count.
        step: The joint angle step in degrees.

    Returns:
        ``(codes, distinct)``: ``(A, T)`` base-3 codes of each tick's joint changes over the
        row's own joints (digits ``action // step + 1``), and ``(A,)`` the distinct codes of
        each row.
    """
    nj = np.ascontiguousarray(nj, dtype=np.int64)
    return _window_codes_nb(_as_is(beh), nj, int(step))
