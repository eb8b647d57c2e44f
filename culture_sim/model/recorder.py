"""Closed exposure windows become rows of the exposures table, labels and last values.

When a window closes, :class:`Recorder` takes only what it leaves behind (actions, what the
agent saw, errors, library sizes, the model watched, births) and queues it; many closed
windows are written at once (:meth:`Recorder.write_closed`): the exposures rows, tradition
labels and fidelity measures, each agent's :class:`Latest` values (what the agent reporters,
the biased choices and ideal learners read) and the :class:`History` the run's results are
made of.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .. import measures
from ..engine import SCRIPTED, Block
from ..measures import acquisitions
from ..measures.traditions import window_codes
from .behaviours import LastBehaviours
from .population import Population, Traditions
from .windows import OpenWindows

__all__ = ["History", "Latest", "Recorder"]


@lru_cache(maxsize=4096)
def _lengths_text(lengths: tuple[float, ...]) -> str:
    # whole lengths as integers (``20|20|20``), others with every digit (``repr``)
    return "|".join(str(int(x)) if float(x).is_integer() else repr(float(x)) for x in lengths)


#: The ``role`` of an agent that is (not) a demonstrator.
_ROLES = ("imitator", "demonstrator")


@dataclass
class Latest:
    """Per agent, its last finished exposure (what its exposures row says).

    ``exposure`` (-1: none yet), ``error`` (nan: did not learn), ``keys`` and ``distinct``
    (-1: none), ``model`` (-1: none), ``phase_identity`` (nan: does not apply), ``code``
    (its tradition code, -1: none), ``still`` (an imitator that did not move at all);
    ``model_error``: its mean error in its last learned window (0 before), as the success
    rule reads it.
    """

    exposure: np.ndarray
    error: np.ndarray
    keys: np.ndarray
    distinct: np.ndarray
    model: np.ndarray
    phase_identity: np.ndarray
    code: np.ndarray
    still: np.ndarray
    model_error: np.ndarray

    @classmethod
    def empty(cls, n: int, traditions: Traditions) -> Latest:
        """Nothing recorded yet; an initial behaviour counts as what the arm performed."""
        code = np.full(n, -1, dtype=np.int64)
        for i, label in traditions.initial_label.items():
            code[i] = traditions.labeller.traditions.index(label)
        return cls(
            exposure=np.full(n, -1, dtype=np.int64),
            error=np.full(n, np.nan),
            keys=np.full(n, -1, dtype=np.int64),
            distinct=np.full(n, -1, dtype=np.int64),
            model=np.full(n, -1, dtype=np.int64),
            phase_identity=np.full(n, np.nan),
            code=code,
            still=np.zeros(n, dtype=bool),
            model_error=np.zeros(n),
        )


@dataclass
class History:
    """Per agent x exposure (``(n, exposures + 1)``): what each recorded window said.

    ``tradition`` (a code of the labeller's names, -1: none), ``acquired``, ``window_start``
    (-1: not recorded), ``attended`` (the model, -1: none) and ``births``.
    """

    tradition: np.ndarray
    acquired: np.ndarray
    window_start: np.ndarray
    attended: np.ndarray
    births: np.ndarray

    @classmethod
    def empty(cls, n: int, exposures: int) -> History:
        """Nothing recorded yet."""
        shape = (n, exposures + 1)
        return cls(
            tradition=np.full(shape, -1, dtype=np.int64),
            acquired=np.zeros(shape, dtype=bool),
            window_start=np.full(shape, -1, dtype=np.int64),
            attended=np.full(shape, -1, dtype=np.int64),
            births=np.zeros(shape, dtype=np.int64),
        )


class Recorder:
    """Closes windows and writes them into the exposures table.

    Args:
        pop: The arms.
        traditions: The seeded traditions (the labeller labels each window).
        windows: The open windows' buffers.
        table: The DataCollector's ``exposures`` table (a dict of columns).
        ctl: The engine's arrays (the model each agent attends to; the scripts a
            generational demonstration becomes).
        with_measures: Compute the fidelity columns.
        embodiments_change: Arms' lengths or joint counts may change during the run.
        one_shape: Every imitator has the same joint count (the labeller may take merged
            batches).
    """

    #: Most window cells (agent-ticks x joints) closed but not yet written.
    max_closed_cells = 2_000_000
    #: Window cells (rows x ticks x joints) whose measures are computed at once when many
    #: windows are written (bounds the temporaries of a large population's batch).
    rows_chunk_cells = 1 << 19

    def __init__(
        self,
        pop: Population,
        traditions: Traditions,
        windows: OpenWindows,
        table: dict,
        ctl,
        *,
        with_measures: bool,
        embodiments_change: bool,
        one_shape: bool,
    ):
        self.pop, self.traditions, self.windows, self.table = pop, traditions, windows, table
        self.ctl, self.with_measures = ctl, with_measures
        self.embodiments_change, self.one_shape = embodiments_change, one_shape
        n = pop.n_agents
        self.latest = Latest.empty(n, traditions)
        self.history = History.empty(n, pop.exposures)
        #: ``{agent id: (lengths, actions)}`` of each agent's last recorded exposure.
        self.last_behaviours = LastBehaviours(pop.ids, pop.index)
        self._closed: list[dict] = []  # closed windows whose rows are not written yet
        self._closed_cells = 0
        # each embodiment's lengths as one tuple and one text, shared by every row and last
        # behaviour of its arms (few embodiments, many windows: a tuple of floats and a text
        # per window were most of the records' memory beside the actions)
        self._lengths_shared: dict[tuple, tuple[tuple, str]] = {}

    # --- closing --------------------------------------------------------------------------
    def close_windows(self, idx, es, modes, library, tick: int) -> None:
        """Close the windows of agents ``idx`` (in order) that ended with exposures ``es``.

        ``library``: the agents' key and action counts now; ``tick``: the boundary's. Only
        what the window leaves behind is taken here (and the lengths when they can change;
        a generational demonstration becomes the next generation's script at once).
        Everything made of it waits until :meth:`write_closed` writes many windows at once:
        at the latest when the model's advance returns, and before anything reads it.
        """
        pop, w = self.pop, self.windows
        beh = w.beh[idx]  # (A, T, nmax), a copy in the buffer's narrow dtype
        es = np.asarray(es, dtype=np.int64)
        if pop.protocol == "generational":
            for k in np.flatnonzero(es == pop.exposures).tolist():
                self.ctl.script[int(idx[k])] = beh[k, :, : pop.n_joints[idx[k]]].astype(np.int64)
        closed = self._batch(
            idx,
            es,
            modes,
            library,
            w.err[idx],
            np.full(len(idx), tick - pop.T),
            beh,
            w.seen[idx] if self.with_measures else None,
        )
        if self.embodiments_change:  # as they were in the window
            att = np.maximum(closed["att"], 0)
            closed["nj"] = pop.n_joints[idx]
            closed["lengths"] = pop.lengths[idx]
            closed["model_nj"] = pop.n_joints[att]
            closed["model_lengths"] = pop.lengths[att]
        self._queue([closed])

    def close_crossed(self, t0: int, crossed, block: Block, ended, stage) -> None:
        """Close the windows that ended inside a block (``Stage.crossings``).

        As :meth:`close_windows` would have at each boundary: one batch per boundary tick.
        """
        bounds, e = crossed
        closing = e <= stage.windows[bounds.agent]  # window e - 1 was recorded
        if not closing.any():
            return
        idx, es = bounds.agent[closing], e[closing] - 1
        tick = bounds.tick[closing]
        beh, seen, err = ended
        batch = self._batch(
            idx,
            es,
            stage.mode[idx],
            (block.keys[closing], block.library_actions[closing]),
            err,
            t0 + tick - self.pop.T,
            beh,
            seen if self.with_measures else None,
        )
        if self.one_shape:  # the labeller may take them at once (see write_closed)
            self._queue([batch])
        else:
            cuts = (np.flatnonzero(np.diff(tick)) + 1).tolist()
            self._queue(
                {k: None if v is None else v[lo:hi] for k, v in batch.items()}
                for lo, hi in itertools.pairwise([0, *cuts, len(idx)])
            )

    def _batch(self, idx, es, modes, library, err, start, beh, seen) -> dict:
        """Closed windows of agents ``idx`` as :meth:`write_closed` reads them.

        ``library``: the key and action counts at the window's end; ``seen``: what each agent
        saw of its model (only fidelity reads it; ``None`` without measures).
        """
        keys, acts = library
        return {
            "idx": idx,
            "es": es,
            "modes": modes,
            "keys": keys,
            "acts": acts,
            "att": self.ctl.attend[idx],
            "err": err,
            "births": self.pop.birth[idx],
            "start": start,
            "beh": beh,
            "seen": seen,
        }

    def _queue(self, batches) -> None:
        """Queue closed-window batches for :meth:`write_closed`; write once enough wait."""
        for batch in batches:
            self._closed.append(batch)
            self._closed_cells += batch["beh"].size
        if self._closed_cells >= self.max_closed_cells:
            self.write_closed()

    # --- writing --------------------------------------------------------------------------
    def write_closed(self) -> None:
        """Write the closed windows waiting: exposures rows, labels, fidelity, last values.

        The same rows, in the same order, as writing each batch of windows when it closed:
        the rows of one window do not depend on another's, except through the tradition
        labeller, which sees the same batches unless merging them cannot change a label
        (:meth:`_labels_of`).
        """
        if not self._closed:
            return
        chunks, self._closed, self._closed_cells = self._closed, [], 0
        c = self._merged(chunks)
        idx, es, beh = c["idx"], c["es"], c["beh"]
        learned = (c["modes"] != SCRIPTED) & ~self.pop.ideal[idx]
        err = c["err"] / self.pop.T
        # an agent may close several windows here: its last one is the last in the order
        _, back = np.unique(idx[::-1], return_index=True)
        last = len(idx) - 1 - back
        self._keep_latest(c, learned, err, last)
        # distinct actions: one base-3 code per row over the agent's own joints
        tick_codes, distinct = window_codes(beh, c["nj"], self.pop.step)  # for traditions
        lengths = self._write_rows(c, learned, err, distinct)
        self._write_fidelity(c, tick_codes, last)
        sizes = [len(ch["idx"]) for ch in chunks]
        labels, acquired = self._labels_of(idx, beh, c["nj"], c["lengths"], tick_codes, sizes)
        h, latest, li = self.history, self.latest, idx[last]
        h.tradition[idx, es] = labels
        h.acquired[idx, es] = acquired
        latest.code[li] = labels[last]
        latest.still[li] = ~self.pop.is_demo[li] & ~beh[last].any(axis=(1, 2))
        latest.distinct[li] = distinct[last]
        names = self.traditions.labeller.names
        self.table["tradition"].extend(names.take(labels.tolist()))
        self.table["acquired"].extend(np.where(self.pop.is_demo[idx], None, acquired).tolist())
        self.last_behaviours.record(idx, beh, lengths, last)

    def _merged(self, chunks: list[dict]) -> dict:
        """The waiting batches as one, with each window's and its model's embodiment."""
        c = (
            dict(chunks[0])  # (one batch, e.g. a population's: no second copy of its arrays)
            if len(chunks) == 1
            else {
                k: None if chunks[0][k] is None else np.concatenate([ch[k] for ch in chunks])
                for k in chunks[0]
            }
        )
        idx, att, pop = c["idx"], c["att"], self.pop
        if not self.embodiments_change:
            model = np.maximum(att, 0)
            c["nj"], c["lengths"] = pop.n_joints[idx], pop.lengths[idx]
            c["model_nj"], c["model_lengths"] = pop.n_joints[model], pop.lengths[model]
        c["model_nj"] = np.where(att >= 0, c["model_nj"], 0)
        return c

    def _keep_latest(self, c: dict, learned, err, last) -> None:
        """Each agent's last values, the stage's error sums and the windows' history."""
        idx, es, att = c["idx"], c["es"], c["att"]
        latest, li = self.latest, idx[last]
        mine = np.flatnonzero(learned)  # what the success rule reads: the last learned window
        _, back = np.unique(idx[mine][::-1], return_index=True)
        mine = mine[len(mine) - 1 - back]
        latest.model_error[idx[mine]] = err[mine, 0]
        latest.exposure[li] = es[last]
        latest.error[li] = np.where(learned[last], err[last, 0], np.nan)
        latest.keys[li] = np.where(learned[last], c["keys"][last], -1)
        latest.model[li] = att[last]
        if learned.any():
            round_err = self.windows.round_err
            np.add.at(round_err[:, 0], es[learned], err[learned, 0])
            np.add.at(round_err[:, 1], es[learned], 1)
        h = self.history
        h.window_start[idx, es] = c["start"]
        h.attended[idx, es] = att
        h.births[idx, es] = c["births"]

    def _write_rows(self, c: dict, learned, err, distinct) -> list[tuple]:
        """The rows' columns up to ``majority_share``; returns each window's lengths."""
        idx, es, att, nj = c["idx"], c["es"], c["att"], c["nj"]
        ids, generation = self.pop.ids, self.pop.generation
        idx_l, nj_l, es_l, att_l = idx.tolist(), nj.tolist(), es.tolist(), att.tolist()
        shared = self._lengths_shared
        lengths = [tuple(row[:k]) for row, k in zip(c["lengths"].tolist(), nj_l, strict=True)]
        lengths = [shared.get(x) or shared.setdefault(x, (x, _lengths_text(x))) for x in lengths]
        table = self.table
        table["agent"].extend(map(ids.__getitem__, idx_l))
        generations = list(map(generation.__getitem__, idx_l))
        table["generation"].extend(generations)
        table["distance"].extend(generations)  # (from the nearest demonstrator: the same)
        table["model"].extend(None if j < 0 else ids[j] for j in att_l)
        table["role"].extend(map(_ROLES.__getitem__, self.pop.is_demo[idx].tolist()))
        table["n_joints"].extend(nj_l)
        table["lengths"].extend(text for _, text in lengths)
        table["exposure"].extend(es_l)
        for col, name in enumerate(("error", "error_action", "error_state", "error_effect")):
            table[name].extend_array(err[:, col], ~learned)
        for name, values in (("library_keys", c["keys"]), ("library_actions", c["acts"])):
            table[name].extend(np.where(learned, values, None).tolist())
        table["distinct_actions"].extend(distinct.tolist())
        table["birth"].extend(c["births"].tolist())
        table["age"].extend((es - c["births"]).tolist())
        table["majority_share"].extend([None] * len(idx_l))  # known once every imitator has it
        return [x for x, _ in lengths]

    def _write_fidelity(self, c: dict, tick_codes, last) -> None:
        """The fidelity columns and ``phase_identity_to_origin`` (``None`` without measures)."""
        table, n = self.table, len(c["idx"])
        fidelity_columns = list(measures.FIDELITY_COLUMNS)
        if not self.with_measures:
            for col in [*fidelity_columns, "phase_identity_to_origin"]:
                table[col].extend([None] * n)
            return
        specs = self.pop.specs
        origin = self.pop.origin[c["idx"]]
        demos, at = np.unique(origin[origin >= 0], return_inverse=True)
        origin_of = np.full(n, -1, dtype=np.int64)
        origin_of[origin >= 0] = at
        origins = [(specs[j].lengths, specs[j].behaviour) for j in demos.tolist()]
        for rows in self._row_chunks(n):  # rows are independent: bounded temporaries
            cols = measures.fidelity_arrays(  # one compiled pass over the windows
                c["beh"][rows],
                c["nj"][rows],
                c["lengths"][rows],
                c["seen"][rows],
                c["model_nj"][rows],
                c["model_lengths"][rows],
                origin_of[rows],
                origins,
                self.pop.step,
            )
            for col in fidelity_columns:
                table[col].extend_array(cols[col], np.isnan(cols[col]))
        phase = self._phase_identities(origin, c["nj"], tick_codes, c["beh"].dtype)
        self.latest.phase_identity[c["idx"][last]] = phase[last]
        table["phase_identity_to_origin"].extend_array(phase, np.isnan(phase))

    def _phase_identities(self, origin, nj, tick_codes, dtype) -> np.ndarray:
        """``phase_identity_to_origin`` of written windows (nan: no origin of their joints).

        ``origin``: each window's origin demonstrator (-1: none); ``tick_codes``: the
        windows' action codes over their own joints (:func:`window_codes`); ``dtype``: the
        windows' actions' (the scripts' codes are read in it, so one compiled variant reads
        both; a script holds the actions its demonstrator's windows recorded).
        """
        step, specs = self.pop.step, self.pop.specs
        demos, at = np.unique(origin[origin >= 0], return_inverse=True)
        scripts = [np.asarray(specs[j].behaviour, dtype=dtype) for j in demos.tolist()]
        refs = [window_codes(a[None], [a.shape[1]], step)[0][0] for a in scripts]
        ref_joints = np.array([a.shape[1] for a in scripts], dtype=np.int64)
        which = np.full(len(origin), -1, dtype=np.int64)
        which[origin >= 0] = at
        if len(scripts):  # another joint count: does not apply
            which[(which >= 0) & (ref_joints[np.maximum(which, 0)] != nj)] = -1
        return acquisitions.phase_identity(tick_codes, refs, which)

    def _row_chunks(self, n: int) -> list[slice]:
        """Slices of ``n`` written windows, :attr:`rows_chunk_cells` cells at a time."""
        step = max(1, self.rows_chunk_cells // max(1, self.pop.T * self.pop.n_max))
        return [slice(lo, min(n, lo + step)) for lo in range(0, n, step)]

    def _labels_of(self, idx, beh, nj, lengths, tick_codes, sizes) -> tuple[np.ndarray, np.ndarray]:
        """Tradition codes and acquisition (``False`` for demonstrators) of written windows.

        ``sizes``: the batches the windows closed in, in order. The labeller's emergent
        classes depend on the batches only where arms of several joint counts are labelled;
        with one joint count, one call over all batches gives the codes of one call per
        batch, so the batches are merged.
        """
        n = len(idx)
        demo = self.pop.is_demo[idx]
        codes = np.full(n, -1, dtype=np.int64)
        acquired = np.zeros(n, dtype=bool)
        bounds = np.cumsum([0, *sizes])
        spans = [(0, n)] if self.one_shape else list(itertools.pairwise(bounds.tolist()))
        labeller = self.traditions.labeller
        for lo, hi in spans:
            imit = lo + np.flatnonzero(~demo[lo:hi])
            if imit.size:
                # no demonstrator among them (most batches): views, not copies of the rows
                rows = slice(lo, hi) if imit.size == hi - lo else imit
                codes[rows], acquired[rows] = labeller.label_codes(
                    beh[rows], nj[rows], lengths[rows], tick_codes[rows]
                )
        seed_code, demos = self.traditions.seed_code, np.flatnonzero(demo)
        codes[demos] = [seed_code[i] for i in idx[demos].tolist()]
        return codes, acquired
