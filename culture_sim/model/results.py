"""What a run produced: the exposures table, the summary, the diffusion tables.

:class:`Results` makes a :class:`RunResult` from the recorder's table and history (the
tradition, acquisition, start, model and birth of every recorded window): majorities per
exposure, convergence and consensus, the diffusion curves and spread
(:mod:`culture_sim.measures.diffusion`), fidelity by distance, who learned from whom, and
the acquisitions and traditions tables (:mod:`culture_sim.measures.acquisitions`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from .. import measures
from ..measures import acquisitions, diffusion
from .behaviours import Behaviours
from .graph import ObservationGraph
from .population import Population, Traditions
from .rows import ColumnRows

__all__ = ["EXPOSURE_COLUMNS", "FLOAT_COLUMNS", "Results", "RunResult"]

#: Per agent x exposure columns produced by the model (the runner prepends run columns).
EXPOSURE_COLUMNS = [
    "agent",
    "generation",
    "model",
    "role",
    "n_joints",
    "lengths",
    "exposure",
    "error",
    "error_action",
    "error_state",
    "error_effect",
    "library_keys",
    "library_actions",
    "distinct_actions",
    "trace_distance_to_model",
    "shape_disparity_to_model",
    "action_identity_to_model",
    "trace_distance_to_origin",
    "shape_disparity_to_origin",
    "action_identity_to_origin",
    "action_edit_distance_to_origin",
    "distance",
    "tradition",
    "acquired",
    "birth",
    "age",
    "majority_share",
    "phase_identity_to_origin",
]

#: The exposures columns of floats (or ``None``), kept as :class:`~.rows.FloatColumn`.
FLOAT_COLUMNS = (
    "error",
    "error_action",
    "error_state",
    "error_effect",
    *measures.FIDELITY_COLUMNS,
    "phase_identity_to_origin",
)


@dataclass
class RunResult:
    """Everything one run produced.

    Attributes:
        exposures: One row per agent x exposure, keys :data:`EXPOSURE_COLUMNS`: each row
            a dict read from the table's columns (:class:`~culture_sim.model.rows.ColumnRows`).
        summary: Run-level measures (``n_agents``, ``n_edges``, ``converged_tick``,
            ``traditions``, ``diversity_shannon``, ``diversity_simpson``, ``consensus``).
        ticks: Per-tick records (``agent, exposure, tick, action, state, tip_x, tip_y, error``)
            as a dict of columns when the model recorded ticks, else ``None``.
        behaviours: ``{agent id: (lengths, actions)}`` of each agent's last recorded exposure
            (actions in degrees, ``(ticks, joints)`` int16), a read-only mapping
            (:class:`~culture_sim.model.behaviours.LastBehaviours`).
        tables: The run's ``diffusion``, ``fidelity_by_distance``, ``transmission``,
            ``acquisitions`` and ``traditions`` rows (:mod:`culture_sim.measures.diffusion`,
            :mod:`culture_sim.measures.acquisitions`).
    """

    exposures: ColumnRows
    summary: dict
    ticks: dict | None = None
    behaviours: Mapping = field(default_factory=dict)
    tables: dict = field(default_factory=dict)


def _ints(x: np.ndarray) -> list:
    return [None if v != v else int(v) for v in x.tolist()]


class Results:
    """The records of a run, made from what the recorder wrote.

    Args:
        pop, network, traditions: The arms, the graph's arrays, the seeded traditions.
        recorder: The exposures table, the history of windows, the last behaviours.
        convergence: The run's convergence detector.
        stable_for: Exposures a behaviour (an agreement) must last.
    """

    def __init__(
        self,
        pop: Population,
        network: ObservationGraph,
        traditions: Traditions,
        recorder,
        convergence,
        stable_for: int,
    ):
        self.pop, self.network, self.traditions = pop, network, traditions
        self.recorder, self.convergence, self.stable_for = recorder, convergence, stable_for

    def run_result(self, running: bool, with_measures: bool, turnover, ticks) -> RunResult:
        """The records of the run so far (``running``: the model may still add rows)."""
        table = self.recorder.table
        majorities = self.majorities()
        share = {e: m[0] for e, m in majorities.items()}
        # the table's columns, no dict per row; copies while the model may still add rows
        columns = {c: list(table[c]) if running else table[c] for c in EXPOSURE_COLUMNS}
        columns["majority_share"] = list(map(share.get, columns["exposure"]))
        stable = self.convergence.ticks[self.stable_for * self.pop.T]
        summary = {
            "n_agents": self.pop.n_agents,
            "n_edges": self.network.n_edges,
            # kept for compatibility: the same as stable_tick (docs/measures.md)
            "converged_tick": stable,
            "stable_tick": stable,
        }
        tables = self.diffusion(summary)
        # a run that is over records nothing more: its last behaviours need no copy
        held = self.recorder.last_behaviours
        last = held.copy() if running else held
        imitators = [s.id for s in self.pop.specs if not s.is_demonstrator and s.id in last]
        summary.update(measures.emergence(Behaviours(last, imitators) if with_measures else []))
        es = sorted(majorities)
        summary["majority_share"] = majorities[es[-1]][0] if es else None
        summary["tradition_survival"] = None
        if turnover is not None and es:
            final = majorities[es[-1]][1]
            tradition = self.recorder.history.tradition[self.pop.imitators]
            carried = [bool((tradition[:, e] == final).any()) for e in es]
            summary["tradition_survival"] = measures.tradition_survival(
                es, carried, [majorities[e][2] for e in es]
            )
        return RunResult(ColumnRows(columns), summary, ticks, last, tables)

    def majorities(self) -> dict[int, tuple[float, int, int]]:
        """``(majority_share, its tradition code, earliest birth)`` per complete exposure.

        Over the imitators, for each exposure every imitator has recorded.
        """
        imit, h = self.pop.imitators, self.recorder.history
        out: dict[int, tuple[float, int, int]] = {}
        if imit.size == 0:
            return out
        X = self.pop.final_exposure + 1
        es = np.flatnonzero((h.window_start[imit, :X] >= 0).all(axis=0))
        if es.size == 0:
            return out
        codes = h.tradition[imit][:, es]  # (imitators, exposures), codes >= 0
        K = int(codes.max()) + 1
        counts = np.bincount(
            (codes + K * np.arange(len(es))[None, :]).ravel(), minlength=K * len(es)
        ).reshape(len(es), K)
        top = np.argmax(counts, axis=1)  # ties: the label seen first
        # measures.consensus: the largest class's share (never below 1 / imitators)
        share = counts.max(axis=1) / len(imit)
        births = h.births[imit][:, es].min(axis=0)
        for e, m, c, b in zip(
            es.tolist(), share.tolist(), top.tolist(), births.tolist(), strict=True
        ):
            out[e] = (m, c, b)
        return out

    def distances(self) -> np.ndarray:
        """Every agent's distance from the nearest demonstrator (nan: none)."""
        return np.array([np.nan if g is None else g for g in self.pop.generation], dtype=float)

    def diffusion(self, summary: dict) -> dict[str, list[dict]]:
        """The diffusion measures (into ``summary``) and the run's diffusion tables."""
        pop, h = self.pop, self.recorder.history
        imit = pop.imitators
        X = pop.final_exposure + 1
        codes = h.tradition[imit, :X]
        acquired = h.acquired[imit, :X]
        dist = self.distances()
        e = diffusion.consensus_exposure(codes, self.network.component[imit], self.stable_for)
        if e is None or (h.window_start[imit, e] < 0).any():
            summary["consensus_tick"] = None
        else:
            summary["consensus_tick"] = int(h.window_start[imit, e].max())
        reached = ~np.isnan(dist[imit])
        summary.update(diffusion.spread(acquired, reached, dist[imit], X - 1))
        summary["t50_acquired"] = acquisitions.t50_acquired(acquired, reached, X - 1)
        names = self.traditions.labeller.names
        n_seeded = len(self.traditions.labeller.traditions)
        return {
            "diffusion": self._curves(codes, acquired, X),
            "fidelity_by_distance": self._fidelity_by_distance(dist, X),
            "transmission": self._transmission(codes, X),
            "acquisitions": self.acquisitions(dist),
            "traditions": ColumnRows(acquisitions.tradition_rows(codes, names, n_seeded)),
        }

    def _curves(self, codes, acquired, X: int) -> ColumnRows:
        """The ``diffusion`` rows: adopters of each seeded tradition per exposure (columns)."""
        traditions = self.traditions
        labeller = traditions.labeller
        seeded = list(range(len(labeller.traditions)))  # their codes
        reach = self.network.reach(traditions.seed_code, len(seeded), self.pop.generation)
        reach = reach[:, self.pop.imitators]
        adopters, reachable = diffusion.diffusion_curves(codes, acquired, seeded, reach)
        adopters = adopters[:, :X]
        share = (adopters / np.maximum(reachable, 1)[:, None]).ravel().tolist()
        has = np.repeat(reachable > 0, X).tolist()
        return ColumnRows(
            {
                "exposure": list(range(X)) * len(seeded),
                "tradition": [t for t in labeller.traditions for _ in range(X)],
                "adopters": adopters.ravel().tolist(),
                "reachable": np.repeat(reachable, X).tolist(),
                "share": [x if ok else None for x, ok in zip(share, has, strict=True)],
            }
        )

    def _fidelity_by_distance(self, dist: np.ndarray, X: int) -> list[dict]:
        """The imitators' final fidelity means by distance from the nearest demonstrator."""
        table = self.recorder.table
        final = (np.asarray(table["role"]) == "imitator") & (np.asarray(table["exposure"]) == X - 1)
        rows_final = np.nonzero(final)[0].tolist()
        index = self.pop.index
        agent_rows = np.array([index[table["agent"][r]] for r in rows_final], dtype=np.int64)
        values = {
            c: np.array([table[c][r] for r in rows_final], dtype=float)  # None -> nan
            for c in diffusion.FIDELITY_MEANS
        }
        got = np.array([bool(table["acquired"][r]) for r in rows_final], dtype=bool)
        return diffusion.fidelity_by_distance(dist[agent_rows], values, got)

    def _transmission(self, codes, X: int) -> ColumnRows:
        """Who learned from whom, the ``transmission`` rows.

        The model's label in the same exposure (generational: the demonstration it
        watched); a demonstrator's is its tradition.

        A row per imitator x exposure, kept as columns (a dict per row would cost more than
        the columns, see rows.py).
        """
        pop, h = self.pop, self.recorder.history
        imit = pop.imitators
        att = h.attended[imit, :X]
        recorded = h.window_start[imit, :X] >= 0
        a_i, a_e = np.nonzero(recorded & (att >= 0))
        model = att[a_i, a_e]
        model_e = np.full_like(a_e, pop.final_exposure) if pop.protocol == "generational" else a_e
        model_code = h.tradition[model, model_e]
        seed_code = self.traditions.codes(pop.n_agents)
        model_code = np.where(seed_code[model] >= 0, seed_code[model], model_code)
        own = codes[a_i, a_e]
        ids, names = pop.ids, self.traditions.labeller.names
        return ColumnRows(
            {
                "agent": [ids[i] for i in imit[a_i].tolist()],
                "exposure": a_e.tolist(),
                "model": [ids[j] for j in model.tolist()],
                "tradition": names.take(own.tolist()),
                "model_tradition": names.take(model_code.tolist()),
                "same_class": (own == model_code).tolist(),
            }
        )

    def acquisitions(self, dist: np.ndarray) -> ColumnRows:
        """``acquisitions.csv``'s rows: per imitator, when it first acquired, from whom.

        ``dist``: every agent's distance from the nearest demonstrator (nan: none). The
        exposure an imitator watched its source in is its own (generational: the source's
        demonstration).
        """
        pop, h = self.pop, self.recorder.history
        imit, n = pop.imitators, pop.n_agents
        X = pop.final_exposure + 1
        first_i, source_i = acquisitions.first_sources(h.acquired[imit, :X], h.attended[imit, :X])
        got = ~np.isnan(first_i)
        first = np.full(n, np.nan)
        first[imit] = first_i
        source = np.full(n, -1, dtype=np.int64)
        source[imit] = source_i
        tradition = np.full(n, -1, dtype=np.int64)
        tradition[imit[got]] = h.tradition[imit[got], first_i[got].astype(np.int64)]
        if pop.protocol == "generational":
            watched = np.full(n, X - 1, dtype=np.int64)
        else:
            watched = np.where(np.isnan(first), 0, first).astype(np.int64)
        seed_code = self.traditions.codes(n)
        valid = acquisitions.valid_links(
            source, watched, tradition, h.tradition[:, :X], h.acquired[:, :X], seed_code
        )
        lengths = acquisitions.path_lengths(source, valid, seed_code >= 0)[imit]
        ids, names = pop.ids, self.traditions.labeller.names
        has = source_i >= 0
        src_dist = np.where(has, dist[np.maximum(source_i, 0)], np.nan)
        return ColumnRows(
            {
                "agent": [ids[i] for i in imit.tolist()],
                "first_exposure": _ints(first_i),
                "source": [ids[j] if j >= 0 else None for j in source_i.tolist()],
                "source_distance": _ints(src_dist),
                "path_length": _ints(lengths),
                "distance": _ints(dist[imit]),
                "tradition": names.take(tradition[imit].tolist()),
            }
        )
