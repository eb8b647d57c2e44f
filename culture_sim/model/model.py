"""CultureModel: ALICE arms on an observation graph, as a Mesa model (§7, §8).

The observation graph is a ``networkx.DiGraph`` over agent ids: an edge ``u -> v`` means *v
observes u*. Agents with a scripted behaviour are demonstrators; all others are ALICE
imitators. Two protocols (docs/alice.md §7):

``concurrent`` (default)
    Every agent updates synchronously each tick and perceives what its model did on the
    previous tick. An agent at graph distance ``d`` from the nearest demonstrator starts its
    exposure windows ``d`` ticks after the demonstrator's, so each window sees one whole
    performance. Agents no demonstrator reaches (rings) start at tick 0 and see their model
    at rest first.
``generational``
    Transmission chains and trees (DAGs): generation ``g`` learns for ``exposures`` exposures
    from generation ``g - 1``'s *demonstration exposure*, one extra exposure in which ``g - 1``
    imitates its own model with exploration off.

Typical use::

    model = CultureModel(specs, graph, exposures=10, rng=7)
    result = model.run()
    result.exposures   # one dict per agent x exposure (the columns of exposures.csv)
"""

from __future__ import annotations

import bisect
import itertools
import operator
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from functools import lru_cache
from typing import NamedTuple

import mesa
import networkx as nx
import numpy as np

from ..engine import EXPLOIT, IDLE, LEARN, SCRIPTED, Block, Bounds, EngineArrays, make_engine
from ..measures import acquisitions, diffusion
from ..measures import fidelity as measures
from ..measures.traditions import (
    ACQUIRED_DISPARITY,
    ACQUIRED_IDENTITY,
    STABLE_FOR,
    TraditionLabeller,
    window_codes,
)
from .agents import AgentSpec, ArmAgent
from .collect import AGENT_REPORTERS, MODEL_REPORTERS, round_ticks
from .rows import ColumnRows, FloatColumn
from .transmission import (
    NOISE_UNIFORMS,
    TurnoverSettings,
    choice_weights,
    copied_behaviour,
    turnover_victims,
)

__all__ = ["CultureModel", "RunResult", "EXPOSURE_COLUMNS"]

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


#: The exposures columns of floats (or ``None``), kept as :class:`FloatColumn`.
FLOAT_COLUMNS = (
    "error",
    "error_action",
    "error_state",
    "error_effect",
    *measures.FIDELITY_COLUMNS,
    "phase_identity_to_origin",
)


class _Due(NamedTuple):
    """Agents of a stage whose windows start at the same tick (see ``_handle_events``)."""

    start: int
    idx: np.ndarray  # the agents, in order
    windows: np.ndarray  # windows each records
    mode: np.ndarray  # their modes in the plan
    scripted: np.ndarray  # those performing a script
    learn: np.ndarray  # those learning
    sync: np.ndarray  # learners reset at each window start
    attend: np.ndarray | None  # the models of the learners when no draw chooses them
    in_order: bool  # an embodiment schedule: one agent after the other


@lru_cache(maxsize=4096)
def _lengths_text(lengths: tuple[float, ...]) -> str:
    # whole lengths as integers (``20|20|20``), others with every digit (``repr``)
    return "|".join(str(int(x)) if float(x).is_integer() else repr(float(x)) for x in lengths)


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
            (:class:`LastBehaviours`).
        tables: The run's ``diffusion``, ``fidelity_by_distance``, ``transmission``,
            ``acquisitions`` and ``traditions`` rows (:mod:`culture_sim.measures.diffusion`,
            :mod:`culture_sim.measures.acquisitions`).
    """

    exposures: ColumnRows
    summary: dict
    ticks: dict | None = None
    behaviours: Mapping = field(default_factory=dict)
    tables: dict = field(default_factory=dict)


class LastBehaviours(Mapping):
    """``{agent id: (lengths, actions)}`` of each agent's last recorded exposure, read-only.

    Held for the whole run, for every agent: one array of the window buffers' dtype (int8
    when every action fits) for all agents, rather than an array, a tuple and a dict entry
    per agent. ``actions`` is handed out as an int16 ``(ticks, joints)`` copy. Agents come
    in the order their first exposure was recorded.

    Args:
        ids: The model's agent ids (index order).
        index: ``{agent id: index}``.
    """

    def __init__(self, ids: Sequence[str], index: dict[str, int]):
        self._ids, self._index = ids, index
        self._beh: np.ndarray | None = None  # (agents, ticks, joints), made at the first record
        self._lengths: list = [None] * len(ids)
        self._held = np.zeros(len(ids), dtype=bool)
        self._order = np.empty(len(ids), dtype=np.int64)
        self._count = 0

    def record(self, idx: np.ndarray, beh: np.ndarray, lengths: list, last: np.ndarray) -> None:
        """Record windows ``last`` of a batch (one per agent) of agents ``idx``.

        Args:
            idx: ``(rows,)`` the agent of each window, in the order they closed.
            beh: ``(rows, ticks, joints)`` their actions.
            lengths: Per window, the agent's lengths (a tuple).
            last: The rows to keep: each agent's last window of the batch.
        """
        _, first = np.unique(idx, return_index=True)
        seen = idx[np.sort(first)]
        new = seen[~self._held[seen]]
        self._order[self._count : self._count + len(new)] = new
        self._count += len(new)
        self._held[new] = True
        store = self._beh
        if store is None:
            store = np.zeros((len(self._ids), *beh.shape[1:]), dtype=beh.dtype)
        elif store.shape[1:] != beh.shape[1:] or np.result_type(store, beh) != store.dtype:
            wide = np.zeros(
                (len(self._ids), *np.maximum(store.shape[1:], beh.shape[1:])),
                dtype=np.result_type(store, beh),
            )
            wide[:, : store.shape[1], : store.shape[2]] = store
            store = wide
        self._beh = store
        agents = idx[last]
        store[agents, : beh.shape[1], : beh.shape[2]] = beh[last]
        for i, k in zip(agents.tolist(), last.tolist(), strict=True):
            self._lengths[i] = lengths[k]

    def copy(self) -> LastBehaviours:
        """A copy that later records do not change."""
        out = LastBehaviours(self._ids, self._index)
        out._beh = None if self._beh is None else self._beh.copy()
        out._lengths, out._held = list(self._lengths), self._held.copy()
        out._order, out._count = self._order.copy(), self._count
        return out

    def __getitem__(self, agent: str) -> tuple[tuple, np.ndarray]:
        i = self._index[agent]
        if not self._held[i]:
            raise KeyError(agent)
        lengths = self._lengths[i]
        return lengths, self._beh[i, :, : len(lengths)].astype(np.int16)

    def __contains__(self, agent) -> bool:
        i = self._index.get(agent)
        return i is not None and bool(self._held[i])

    def __iter__(self):
        return (self._ids[i] for i in self._order[: self._count].tolist())

    def __len__(self) -> int:
        return self._count


class _Behaviours(Sequence):
    """The ``(lengths, actions)`` of agents ``ids`` in a :class:`LastBehaviours`, made when read.

    What :func:`culture_sim.measures.fidelity.emergence` reads: a list would hold an int16 copy of
    every agent's behaviour at once, beside the store.
    """

    __slots__ = ("_last", "_ids")

    def __init__(self, last: LastBehaviours, ids: list[str]):
        self._last, self._ids = last, ids

    def __len__(self) -> int:
        return len(self._ids)

    def __getitem__(self, k):
        if isinstance(k, slice):
            return [self._last[a] for a in self._ids[k]]
        return self._last[self._ids[k]]


class _Segments(Sequence):
    """Segment ``i`` of ``values``: ``values[offsets[i]:offsets[i + 1]]`` (a view, made on use)."""

    __slots__ = ("values", "offsets")

    def __init__(self, values: np.ndarray, offsets: np.ndarray):
        self.values, self.offsets = values, offsets

    def __len__(self) -> int:
        return len(self.offsets) - 1

    def __getitem__(self, i):
        if not isinstance(i, int | np.integer):
            raise TypeError("a segment index is an integer")
        if not -len(self) <= i < len(self):
            raise IndexError(i)
        i %= len(self)
        return self.values[self.offsets[i] : self.offsets[i + 1]]


#: Levels of the graph search narrower than this are taken one arm at a time (``_bfs``).
NARROW_LEVEL = 64


def _narrow_level(frontier, d, off, targets, hops, origin) -> np.ndarray:
    """One level ``d`` of :meth:`CultureModel._bfs` from the arms ``frontier``, in Python.

    The same as the numpy level: an arm first reached at ``d`` takes hops ``d`` and the least
    origin among the frontier arms that reach it. Returns the next frontier, sorted.
    """
    reached = {}
    for u in frontier:
        o = int(origin[u])
        for v in targets[off[u] : off[u + 1]]:
            if hops[v] < 0 and o < reached.get(v, o + 1):
                reached[v] = o
    nxt = sorted(reached)
    for v in nxt:
        hops[v] = d
        origin[v] = reached[v]
    return np.array(nxt, dtype=np.int64)


class CultureModel(mesa.Model):
    """Rabit arms imitating each other over an observation graph.

    Args:
        agents: The arms, in order (demonstrators have a ``behaviour``).
        graph: Observation graph over the agents' ids (``u -> v``: v observes u); default a
            chain in the order given. A graph whose nodes are the ids in agent order, without
            self-loops (what a scenario builds), becomes :attr:`graph` as it is, no copy; any
            other is copied over the ids (names as ``str``, self-loops left out). The model
            never changes either: it reads the graph once, as arrays, while it is built.
        exposures: Learning exposures (per generation in the generational protocol).
        protocol: ``concurrent`` or ``generational``.
        ticks_per_exposure: Window length where no demonstrator fixes it.
        step: Joint angle step in degrees.
        record_ticks: Keep the per-tick table.
        engine: ``fast`` (compiled), ``reference`` (plain Python) or ``auto`` (fast when every
            imitator uses a built-in generating mechanism).
        max_period: Longest period that counts as a stable behaviour for convergence.
        rng: Seed or ``numpy.random.Generator``; the only source of randomness.
        measures: Compute the fidelity columns of each exposures row and the run's emergence
            summary; ``False`` leaves them ``None`` (large populations: those measures cost
            more than the simulation). Tradition labels and the diffusion measures are
            computed either way (they are vectorised).
        turnover: Replace imitators by naive learners every so many exposures
            (concurrent protocol only).
        acquired_identity: Share of equal ticks (best cyclic shift) at which an imitator of a
            demonstrator's joint count has acquired its tradition.
        acquired_disparity: Largest shape disparity at which an imitator of another joint
            count has acquired a demonstrator's tradition.
        stable_for: Exposures a behaviour must stay periodic for ``stable_tick``, and an
            agreement must last for ``consensus_tick``.
        collect: Fill the ``datacollector``'s model and agent reporters at the end of every
            exposure (:mod:`culture_sim.model.collect`); the batch runner turns it off, since
            the exposures table holds the same numbers.
        step_by: What one :meth:`step` advances: ``tick`` (default) or ``exposure`` (to the
            end of the next exposure of the whole population; what ``mesa.batch_run`` wants).

    The Mesa loop: ``while model.running: model.step()`` (or ``model.run_model()``) runs the
    experiment to its end and gives the same records as :meth:`run`; ``running`` turns False
    after the last tick, and stepping past the end does nothing.
    """

    #: Longest block the engine steps at once, in agent-ticks (bounds the Block's memory).
    max_block_cells = 2_000_000
    #: Most window cells (agent-ticks x joints) closed but not yet written (bounds their memory).
    max_closed_cells = 2_000_000
    #: Let an engine that can (the compiled one) perform the window boundaries that only
    #: restart arms inside a block, so that one kernel call covers many windows
    #: (:meth:`_crossings`); ``False``: one block per window, the boundaries handled here.
    windows_in_kernel = True

    def __init__(
        self,
        agents: Sequence[AgentSpec],
        graph: nx.DiGraph | None = None,
        *,
        exposures: int = 10,
        protocol: str = "concurrent",
        ticks_per_exposure: int = 72,
        step: int = 10,
        record_ticks: bool = False,
        engine: str = "auto",
        max_period: int = 1,
        rng=None,
        measures: bool = True,
        turnover: TurnoverSettings | None = None,
        acquired_identity: float = ACQUIRED_IDENTITY,
        acquired_disparity: float = ACQUIRED_DISPARITY,
        stable_for: int = STABLE_FOR,
        collect: bool = True,
        step_by: str = "tick",
    ):
        super().__init__(rng=rng)
        self.with_measures = bool(measures)
        if step_by not in ("tick", "exposure"):
            raise ValueError(f"step_by must be 'tick' or 'exposure', got {step_by!r}")
        self.step_by = step_by
        if protocol not in ("concurrent", "generational"):
            raise ValueError(f"protocol must be 'concurrent' or 'generational', got {protocol!r}")
        if exposures < 1:
            raise ValueError(f"exposures must be >= 1, got {exposures}")
        self.specs = list(agents)
        if turnover is not None and protocol == "generational":
            raise ValueError(
                "turnover needs the concurrent protocol: a generational chain's generations "
                "learn one after the other, so there is no population to renew"
            )
        self.turnover = turnover
        self.protocol = protocol
        self.exposures = int(exposures)
        self.step_deg = int(step)
        self.record_ticks = record_ticks
        self.max_period = int(max_period)
        for name, v in (
            ("acquired_identity", acquired_identity),
            ("acquired_disparity", acquired_disparity),
        ):
            if not 0.0 <= float(v) <= 1.0:
                raise ValueError(f"{name} must be in [0, 1], got {v}")
        if int(stable_for) < 1:
            raise ValueError(f"stable_for must be >= 1, got {stable_for}")
        self.stable_for = int(stable_for)
        ids = [s.id for s in self.specs]
        if len(set(ids)) != len(ids):
            dup = sorted({i for i in ids if ids.count(i) > 1})
            raise ValueError(f"duplicate agent ids: {dup}")
        self.index = {a: i for i, a in enumerate(ids)}
        self._ids = ids
        self.graph = self._check_graph(graph, ids)
        self._read_graph()
        self._check_specs()

        n = len(self.specs)
        self.n_agents = n
        self.n_joints = np.array([len(s.lengths) for s in self.specs], dtype=np.int64)
        self.n_max = int(self.n_joints.max())
        newcomer_joints = 0
        if turnover is not None and turnover.embodiment == "population":
            newcomer_joints = max(len(lengths) for lengths, _ in turnover.embodiments)
            self.n_max = max(self.n_max, newcomer_joints)
        self.lengths = np.zeros((n, self.n_max))
        for i, s in enumerate(self.specs):
            self.lengths[i, : len(s.lengths)] = s.lengths
        self.demonstrators = [i for i, s in enumerate(self.specs) if s.is_demonstrator]
        lens = {len(self.specs[i].behaviour) for i in self.demonstrators}
        if len(lens) > 1:
            raise ValueError(
                "all demonstrators' behaviours must have the same length "
                f"(one exposure); got lengths {sorted(lens)}"
            )
        self.T = lens.pop() if lens else int(ticks_per_exposure)
        self.generation = self._generations()
        self._check_initial()
        seeds = self._initial_seeds()
        self.labeller = TraditionLabeller(
            [
                (self.specs[i].id, self.specs[i].lengths, self.specs[i].behaviour)
                for i in self.demonstrators
            ]
            + seeds,
            acquired_identity=acquired_identity,
            acquired_disparity=acquired_disparity,
            step=self.step_deg,
        )
        self._label_initials(seeds)
        labels = self.labeller.seed_label
        self._seed_code = {
            i: self.labeller.traditions.index(lab)
            for i, lab in zip(self.demonstrators, labels[: len(self.demonstrators)], strict=True)
        }
        # each agent's models (its predecessors, sorted) and their edge weights: segments of
        # the edge arrays, not a list per agent
        self._models = _Segments(self._pred_src, self._pred_off)
        self._weights = _Segments(self._pred_w, self._pred_off)

        # Control arrays read by the engine.
        self.mode = np.full(n, IDLE, dtype=np.int64)
        self.attend = np.full(n, -1, dtype=np.int64)
        self.start = np.zeros(n, dtype=np.int64)
        self.script: list[np.ndarray | None] = [s.behaviour for s in self.specs]
        #: ideal learners: scripted by the model at each window from what they attend to
        self._ideal = np.array([s.is_ideal for s in self.specs], dtype=bool)
        self._sync = np.array(
            [s.is_ideal or (not s.is_demonstrator and s.alice.synchronize) for s in self.specs],
            dtype=bool,
        )
        self.u_offset = np.zeros(n, dtype=np.int64)
        total = 0
        for i, s in enumerate(self.specs):
            if not s.is_demonstrator and not s.is_ideal and s.alice.generator == "random":
                self.u_offset[i] = total
                # a proposal is a sequence of up to `imitator` actions (granularity); a
                # newcomer (turnover) may have more joints than the node's first occupant
                joints = max(len(s.lengths), newcomer_joints)
                total += s.alice.proposals * joints * s.alice.granularity.imitator
        # copy noise reads its uniforms after the proposals' (no noise: the same stream)
        self.noise = np.zeros(n)
        self.noise_offset = np.zeros(n, dtype=np.int64)
        for i, s in enumerate(self.specs):
            if not s.is_demonstrator and not s.is_ideal and s.transmission.noise > 0:
                self.noise[i] = s.transmission.noise
                self.noise_offset[i] = total
                total += NOISE_UNIFORMS
        self.n_uniforms = total
        self._init_transmission()
        self._agent_seed = int(self.rng.integers(2**63))

        self.arms = [ArmAgent(self, s, i) for i, s in enumerate(self.specs)]
        for a in self.arms:
            a.generation = self.generation[a.index]
        self.engine = self._make_engine(engine)
        self.collect = bool(collect)
        #: The model reporters' values at the last collection (``None`` before the first).
        self.reported_exposure: int | None = None
        self.reported_generation: int | None = None
        self.mean_error: float | None = None
        self.traditions: int | None = None
        self.consensus: float | None = None
        self.majority_share: float | None = None
        self.datacollector = mesa.DataCollector(
            model_reporters=dict(MODEL_REPORTERS) if self.collect else None,
            agent_reporters=dict(AGENT_REPORTERS) if self.collect else None,
            tables={"exposures": EXPOSURE_COLUMNS},
        )
        # the float columns (a quarter of a list's memory; they read as the lists would)
        table = self.datacollector.tables["exposures"]
        for c in FLOAT_COLUMNS:
            table[c] = FloatColumn(table[c])
        # each agent's last finished exposure (what its exposures row says; agent reporters)
        self._last_exposure = np.full(n, -1, dtype=np.int64)
        self._last_error = np.full(n, np.nan)
        self._last_keys = np.full(n, -1, dtype=np.int64)
        self._last_distinct = np.full(n, -1, dtype=np.int64)
        self._last_model = np.full(n, -1, dtype=np.int64)
        #: each agent's ``phase_identity_to_origin`` in its last finished exposure (nan:
        #: does not apply), read by :attr:`ArmAgent.phase_identity_to_origin`
        self.last_phase_identity = np.full(n, np.nan)
        self.tick = 0
        #: ``{agent id: (lengths, actions)}`` of each agent's last recorded exposure.
        self.last_behaviours = LastBehaviours(self._ids, self.index)
        self._ticks_chunks: list = []
        #: closed windows whose rows are not written yet (see :meth:`_close_windows`)
        self._closed: list[dict] = []
        self._closed_cells = 0
        # each embodiment's lengths as one tuple and one text, shared by every row and last
        # behaviour of its arms (few embodiments, many windows: a tuple of floats and a text
        # per window were most of the records' memory beside the actions)
        self._lengths_shared: dict[tuple, tuple[tuple, str]] = {}
        self._is_demo = np.array([s.is_demonstrator for s in self.specs], dtype=bool)
        shapes = {len(s.lengths) for s in self.specs if not s.is_demonstrator}
        if turnover is not None and turnover.embodiment == "population":
            shapes |= {len(lengths) for lengths, _ in turnover.embodiments}
        #: every imitator has the same joint count (the labeller may take merged batches)
        self._one_shape = len(shapes) <= 1
        #: arms' lengths or joint counts may change during the run (turnover, schedules)
        self._embodiments_change = turnover is not None or any(
            s.schedule is not None for s in self.specs
        )
        self._plan()

    # --- set-up -----------------------------------------------------------------------
    def _init_transmission(self) -> None:
        """State of the transmission rules and turnover (model choice, births, last errors)."""
        n = self.n_agents
        imitating = [not s.is_demonstrator for s in self.specs]
        #: agents choosing by a rule other than edge weight
        self._biased = np.array(
            [
                im and s.transmission.choice != "weight"
                for im, s in zip(imitating, self.specs, strict=True)
            ],
            dtype=bool,
        )
        #: each agent's mean error in its last exposure (0: demonstrators, no exposure yet),
        #: as the success rule reads it
        self._model_error = np.zeros(n)
        #: the exposure at which each node's current occupant arrived
        self.birth = np.zeros(n, dtype=np.int64)
        #: tradition code (``labeller.names``) of each agent's last recorded exposure (-1: none)
        self._last_code = np.full(n, -1, dtype=np.int64)
        #: imitators whose last recorded exposure had no movement at all (``naive: ignore``)
        self._last_still = np.zeros(n, dtype=bool)
        for i, s in enumerate(self.specs):  # an initial behaviour: what it performed before
            if s.initial is not None:
                self._last_code[i] = self.labeller.traditions.index(self._initial_label[i])
        self._prestige: dict[str, np.ndarray] = {}
        self._victims: dict[int, tuple[np.ndarray, list]] = {}
        for s in self.specs:  # a missing prestige attribute fails before the run
            if not s.is_demonstrator and s.transmission.choice == "prestige":
                self._prestige_of(s.transmission.prestige)

    def _prestige_of(self, name: str) -> np.ndarray:
        """Each agent's prestige: how many watch it, or a numeric node attribute ``name``.

        ``in_degree`` counts an arm's observers: its in-degree as the one attended to, which
        is its out-degree in the observation graph (``u -> v``: v observes u).
        """
        if name not in self._prestige:
            if name == "in_degree":
                values = np.bincount(self._src, minlength=self.n_agents).tolist()
            else:
                values = []
                for a in self._ids:
                    v = self.graph.nodes[a].get(name)
                    if isinstance(v, bool) or not isinstance(v, int | float) or not v > 0:
                        raise ValueError(
                            f"prestige {name!r}: node {a} needs a numeric attribute "
                            f"{name} > 0, got {v!r}"
                        )
                    values.append(v)
            self._prestige[name] = np.asarray(values, dtype=float)
        return self._prestige[name]

    def _check_graph(self, graph, ids) -> nx.DiGraph:
        if graph is None:
            graph = nx.DiGraph()
            graph.add_nodes_from(ids)
            graph.add_edges_from(zip(ids, ids[1:], strict=False))
        if not isinstance(graph, nx.DiGraph):
            raise TypeError("graph must be a networkx.DiGraph (u -> v: v observes u)")
        # already the observation graph over the ids: a copy would cost more than the rest
        # of building a large population (and the model never changes its graph)
        if list(graph) == ids and nx.number_of_selfloops(graph) == 0:
            return graph
        unknown = sorted(set(map(str, graph.nodes)) - set(ids))
        if unknown:
            raise ValueError(f"graph names unknown agents: {unknown[:5]}")
        g = nx.DiGraph()
        g.add_nodes_from(ids)
        for u, d in graph.nodes(data=True):  # node attributes (prestige) are kept
            g.nodes[str(u)].update(d)
        g.add_edges_from((str(u), str(v), d) for u, v, d in graph.edges(data=True) if u != v)
        return g

    def _read_graph(self) -> None:
        """The graph's edges as arrays, once: what every use of the graph reads.

        ``_src``, ``_dst`` (agent indices) in the graph's edge order; ``_pred_src`` and
        ``_pred_w`` (weights, 1 where none) the same edges by target, each target's
        sources sorted, from ``_pred_off[v]`` to ``_pred_off[v + 1]`` (its in-degree).
        """
        n, index = len(self._ids), self.index
        # networkx's own successor dicts (what graph.edges walks), read by C-level maps: a
        # sixth of the time of a view's (u, v, weight) per edge at 10^5 arms
        succ = self.graph._succ
        chain = itertools.chain.from_iterable
        out = np.fromiter(map(len, succ.values()), dtype=np.int64, count=len(succ))
        m = int(out.sum())
        self._src = np.repeat(np.fromiter(map(index.__getitem__, succ), dtype=np.int64), out)
        self._dst = np.fromiter(map(index.__getitem__, chain(succ.values())), np.int64, count=m)
        data = chain(map(operator.methodcaller("values"), succ.values()))
        w = np.array(list(map(operator.methodcaller("get", "weight", 1.0), data)), float)
        order = np.lexsort((self._src, self._dst))
        self._pred_src, self._pred_w = self._src[order], w[order]
        self._pred_off = np.zeros(n + 1, dtype=np.int64)
        np.cumsum(np.bincount(self._dst, minlength=n), out=self._pred_off[1:])

    def _bfs(self) -> tuple[np.ndarray, np.ndarray]:
        """Hops from the nearest demonstrator to each agent (-1: none reaches it), and which.

        A breadth-first search from all demonstrators at once, a level at a time over the
        edge arrays. An agent's origin is the first demonstrator (in agent order) at its
        distance: the least origin among its predecessors one hop nearer (a demonstrator's
        own is itself). A wide level is taken in a few numpy calls; a level narrower than
        :data:`NARROW_LEVEL` arms one arm at a time in Python, since numpy's cost per call
        would otherwise make a long chain (one arm a level) quadratic-looking: 10^5 levels.
        """
        n = self.n_agents
        order = np.argsort(self._src, kind="stable")
        targets = self._dst[order]
        off = np.zeros(n + 1, dtype=np.int64)
        np.cumsum(np.bincount(self._src, minlength=n), out=off[1:])
        hops = np.full(n, -1, dtype=np.int64)
        origin = np.full(n, n, dtype=np.int64)
        frontier = np.array(self.demonstrators, dtype=np.int64)
        hops[frontier] = 0
        origin[frontier] = frontier
        lists = None  # off and targets as lists, for the narrow levels
        d = 0
        while frontier.size:
            d += 1
            if frontier.size < NARROW_LEVEL:
                if lists is None:
                    lists = off.tolist(), targets.tolist()
                frontier = _narrow_level(frontier.tolist(), d, *lists, hops, origin)
                continue
            deg = off[frontier + 1] - off[frontier]
            total = int(deg.sum())
            at = np.repeat(off[frontier] - np.cumsum(deg) + deg, deg) + np.arange(total)
            v, o = targets[at], np.repeat(origin[frontier], deg)
            new = hops[v] < 0
            v, o = v[new], o[new]
            hops[v] = d
            np.minimum.at(origin, v, o)
            frontier = np.unique(v)
        origin[hops < 0] = -1
        return hops, origin

    def _check_specs(self) -> None:
        observed = np.diff(self._pred_off).tolist()  # each agent's in-degree
        for s, models in zip(self.specs, observed, strict=True):
            if s.is_demonstrator:
                b = np.asarray(s.behaviour)
                if b.ndim != 2 or b.shape[1] != len(s.lengths) or len(b) == 0:
                    raise ValueError(
                        f"agent {s.id}: behaviour actions must have "
                        f"{len(s.lengths)} joint changes each"
                    )
                if not np.all(np.isin(b, (-self.step_deg, 0, self.step_deg))):
                    raise ValueError(
                        f"agent {s.id}: behaviour values must be in "
                        f"{{-{self.step_deg}, 0, {self.step_deg}}}"
                    )
            elif models == 0:
                raise ValueError(
                    f"imitator {s.id} observes nobody: give it an in-edge "
                    "(u -> v means v observes u)"
                )
            if s.schedule is not None:
                for e in range(self.exposures):
                    lengths = s.schedule.lengths_at(e, s.lengths)
                    if len(lengths) != len(s.lengths) or min(lengths) <= 0:
                        raise ValueError(
                            f"agent {s.id}: the embodiment schedule gives "
                            f"lengths {list(lengths)} at exposure {e}; it must "
                            "keep the joint count and positive lengths"
                        )

    def _generations(self) -> list[int | None]:
        ids = self._ids
        hops, self._origins = self._bfs()
        self._origins[self.demonstrators] = -1
        gens: list[int | None] = hops.tolist()
        for i in np.flatnonzero(hops < 0).tolist():
            gens[i] = None
        if self.protocol == "generational":
            if not self.demonstrators:
                raise ValueError("the generational protocol needs at least one demonstrator")
            if not nx.is_directed_acyclic_graph(self.graph):
                cycle = [u for u, _ in nx.find_cycle(self.graph)]
                raise ValueError(
                    "the generational protocol needs a graph without cycles; "
                    f"found the cycle {' -> '.join(cycle + cycle[:1])}"
                )
            lost = [a for a, g in zip(ids, gens, strict=True) if g is None]
            if lost:
                raise ValueError(
                    "in the generational protocol every imitator needs a path "
                    f"from a demonstrator; none reaches {lost[:5]}"
                )
        return gens

    def _make_engine(self, engine: str):
        self.engine_arrays = EngineArrays(
            step=self.step_deg,
            n_joints=self.n_joints,
            lengths=self.lengths,
            mode=self.mode,
            attend=self.attend,
            start=self.start,
            u_offset=self.u_offset,
            script=self.script,
            settings=[None if s.is_demonstrator or s.is_ideal else s.alice for s in self.specs],
            agent_seed=self._agent_seed,
            noise=self.noise,
            noise_offset=self.noise_offset,
            ticks_per_exposure=self.T,
        )
        return make_engine(engine, self.engine_arrays)

    # --- the schedule of a run ----------------------------------------------------------
    def _plan(self) -> None:
        """Lay out the stages of the run: (first tick, ticks, {agent: (mode, start, windows)})."""
        n, T, E = self.n_agents, self.T, self.exposures
        self.stages: list[tuple[int, int, dict]] = []
        # An imitator reading segments of k model actions starts k ticks after its model
        # (granularity, alice/segments.py); with single actions the lag is 1 tick per level.
        lag = [
            0 if s.is_demonstrator else s.alice.granularity.model for s in self.specs
        ]  # fmt: skip
        if self.protocol == "concurrent":
            plan = {}
            start = self._lagged_depths(lag)
            for i in range(n):
                role = SCRIPTED if self.specs[i].is_demonstrator else LEARN
                plan[i] = (role, start[i], E)
            self.stages.append((0, max(start) + E * T, plan))
        else:
            t0 = 0
            for g in range(1, max(self.generation) + 1):
                plan, longest = {}, 1
                for i in range(n):
                    if self.generation[i] == g - 1:
                        plan[i] = (SCRIPTED, t0, E if g == 1 else 0)
                    elif self.generation[i] == g:
                        plan[i] = (LEARN, t0 + lag[i], E + 1)
                        longest = max(longest, lag[i])
                self.stages.append((t0, longest + (E + 1) * T, plan))
                t0 += longest + (E + 1) * T
        self.total_ticks = sum(s[1] for s in self.stages)
        #: ``(tick, stage, exposure)`` of each round (the DataCollector's collection points).
        self.rounds = round_ticks(self.stages, T)
        self._round_at = {t: r for r, (t, _, _) in enumerate(self.rounds)}
        self._round_ticks = [t for t, _, _ in self.rounds]
        self._n_rounds_done = 0
        self._handled: tuple[int, int] | None = None
        self._stage = -1
        self._imitator_idx = np.array(
            [i for i in range(n) if not self.specs[i].is_demonstrator], dtype=np.int64
        )
        self._convergence = measures.ConvergenceDetector(
            len(self._imitator_idx), self.max_period, T, also=(self.stable_for * T,)
        )
        # per agent x exposure: tradition (a code of labeller.names, -1 = none), acquisition
        self._tradition = np.full((n, E + 1), -1, dtype=np.int64)
        self._acquired = np.zeros((n, E + 1), dtype=bool)
        self._window_start = np.full((n, E + 1), -1, dtype=np.int64)
        self._attended = np.full((n, E + 1), -1, dtype=np.int64)
        self._births = np.zeros((n, E + 1), dtype=np.int64)

    def _lagged_depths(self, lag: list[int]) -> list[int]:
        """First window tick of each agent: the sum of the lags from the nearest demonstrator.

        With every lag 1 this is the graph distance (:attr:`generation`); agents no
        demonstrator reaches start at 0.
        """
        if all(x <= 1 for x in lag) or not self.demonstrators:
            return [self.generation[i] or 0 for i in range(self.n_agents)]
        ids = self._ids
        dist = nx.multi_source_dijkstra_path_length(
            self.graph,
            [ids[i] for i in self.demonstrators],
            weight=lambda u, v, d: lag[self.index[v]],
        )
        return [int(dist.get(a, 0)) for a in ids]

    def _enter_stage(self, k: int) -> None:
        t0, _, plan = self.stages[k]
        self._stage, self._plan_now = k, plan
        self.mode[:] = IDLE
        self.attend[:] = -1
        n, nmax, T = self.n_agents, self.n_max, self.T
        self._window = np.full(n, -1, dtype=np.int64)
        # the open windows' actions in degrees (-step, 0 or step): int8 (int16 for a step
        # over 127) holds them in an eighth of int64's memory, most of a large population's
        # while it runs; read widened to int64
        small = np.int8 if self.step_deg <= np.iinfo(np.int8).max else np.int16
        self._beh = np.zeros((n, T, nmax), dtype=small)
        self._seen = np.zeros((n, T, nmax), dtype=small)
        self._err = np.zeros((n, 4))
        self._last_actions = np.zeros((n, nmax), dtype=np.int64)
        # imitators' error sums and counts per exposure of this stage (mean_error)
        n_rounds = max((w for _, _, w in plan.values()), default=0)
        self._round_err = np.zeros((n_rounds, 2))
        for i, (mode, start, _) in plan.items():
            self.start[i] = start
            if mode == SCRIPTED and self.script[i] is None:
                raise RuntimeError(f"agent {self.specs[i].id} has no demonstration to perform")
        end = t0 + self.stages[k][1]
        self._stage_end = end
        self._events = sorted(
            {t for _, start, _ in plan.values() for t in range(start, end + 1, T)} | {end}
        )
        self._event_set = set(self._events)
        # the plan as arrays (plan order is agent order), and who is due at each start
        self._plan_idx = np.fromiter(plan.keys(), dtype=np.int64, count=len(plan))
        self._plan_windows = np.zeros(n, dtype=np.int64)
        self._plan_mode = np.zeros(n, dtype=np.int64)
        for i, (mode, _, windows) in plan.items():
            self._plan_windows[i] = windows
            self._plan_mode[i] = mode
        by_start: dict[int, list[int]] = {}
        for i, (_, start, _) in plan.items():
            by_start.setdefault(start, []).append(i)
        self._due_by_start = {s: np.array(v, dtype=np.int64) for s, v in by_start.items()}
        self._groups = [self._group(s, due) for s, due in self._due_by_start.items()]
        self._fused = self._fusable()
        # who restarts outstretched at a boundary after the first (and before a demonstration)
        self._resets = (self._plan_mode == SCRIPTED) | self._sync

    def _fusable(self) -> tuple[int, int] | None:
        """The ticks ``[from, until)`` whose window boundaries the engine may perform.

        When every boundary after an agent's first window only closes the window, restarts
        the arm (scripts always, learners that synchronise) and reopens it with the same
        mode and model, nothing the model decides there depends on the run: the engine can
        perform those boundaries inside a block (:class:`~culture_sim.engine.Bounds`) and
        the model closes the windows from the block afterwards, the same numbers in the same
        order. That holds once every agent's first window is open, and in the generational
        protocol until the first demonstration (exploit) window opens. Not so with a draw of
        the model to watch (or a biased choice), turnover or embodiment changes: those stages
        keep one block per window (``None``).
        """
        if not (
            self.windows_in_kernel
            and getattr(self.engine, "takes_bounds", False)
            and not self._embodiments_change
            and not self._biased.any()
            and not self._ideal.any()
            and all(g.attend is not None and not g.in_order for g in self._groups)
        ):
            return None
        idx = self._plan_idx
        until = self._stage_end
        if self.protocol == "generational":  # the demonstrations: a mode and a reset
            learn = idx[self._plan_mode[idx] != SCRIPTED]
            until = int((self.start[learn] + self.exposures * self.T).min(initial=until))
        return int(self.start[idx].max(initial=0)), until

    def _group(self, start: int, due: np.ndarray) -> _Due:
        """What stays the same at every window boundary of the agents starting at ``start``."""
        mode = self._plan_mode[due]
        learn = due[mode != SCRIPTED]
        multi = bool((self._pred_off[learn + 1] - self._pred_off[learn] > 1).any())
        return _Due(
            start=start,
            idx=due,
            windows=self._plan_windows[due],
            mode=mode,
            scripted=due[mode == SCRIPTED],
            learn=learn,
            sync=learn[self._sync[learn]],
            # no draw to make: the one model each watches
            attend=None if multi or self._biased[learn].any() else self._choose_models(learn),
            in_order=any(self.specs[i].schedule is not None for i in due.tolist()),
        )

    def _handle_events(self, t: int) -> None:
        """Window boundaries at tick ``t``: close the old window, open the next one."""
        T, E = self.T, self.exposures
        groups = [g for g in self._groups if t >= g.start and (t - g.start) % T == 0]
        if len(groups) == 1 and not groups[0].in_order:
            return self._handle_group(t, groups[0])
        parts = [g.idx for g in groups]
        if not parts:
            return
        due = np.sort(np.concatenate(parts)) if len(parts) > 1 else parts[0]
        if any(self.specs[i].schedule is not None for i in due.tolist()):
            # an embodiment change may be read by a later agent's window: keep the order
            return self._handle_events_in_order(t)
        # Nothing a window opening changes is read by another agent's window closing: close
        # them all (in agent order), then open them all, with the same draws in the same order.
        start = self.start[due]
        e = (t - start) // T
        windows = self._plan_windows[due]
        closing = (e > 0) & (e <= windows)
        if closing.any():
            self._close_windows(due[closing], e[closing] - 1, self._plan_mode[due[closing]])
        if t >= self._stage_end:
            return
        scripted = self._plan_mode[due] == SCRIPTED
        if scripted.any():
            idx = due[scripted]
            self.mode[idx] = SCRIPTED
            self.engine.reset(idx)
        learn = ~scripted
        if not learn.any():
            return
        idx, e = due[learn], e[learn]
        if self.turnover is not None:
            self._replace_due(idx, e)
        self._window[idx] = e
        exploit = (e == E) if self.protocol == "generational" else np.zeros(len(idx), bool)
        sync = self._sync[idx]
        reset = sync | (e == 0) | exploit
        if reset.any():
            self.engine.reset(idx[reset])
        self.mode[idx] = np.where(exploit, EXPLOIT, LEARN)
        self.attend[idx] = self._choose_models(idx)
        self._err[idx] = 0.0
        self._copy_attended(idx)

    def _handle_group(self, t: int, g: _Due) -> None:
        """:meth:`_handle_events` when one group of agents is due (they share the exposure)."""
        e = (t - g.start) // self.T
        if e > 0:
            closing = g.windows >= e
            if closing.all():
                self._close_windows(g.idx, np.full(len(g.idx), e - 1), g.mode)
            elif closing.any():
                idx = g.idx[closing]
                self._close_windows(idx, np.full(len(idx), e - 1), g.mode[closing])
        if t >= self._stage_end:
            return
        if g.scripted.size:
            self.mode[g.scripted] = SCRIPTED
            self.engine.reset(g.scripted)
        idx = g.learn
        if not idx.size:
            return
        if self.turnover is not None:
            self._replace_due(idx, np.full(len(idx), e))
        self._window[idx] = e
        exploit = self.protocol == "generational" and e == self.exposures
        if e == 0 or exploit:
            self.engine.reset(idx)
        elif g.sync.size:
            self.engine.reset(g.sync)
        self.mode[idx] = EXPLOIT if exploit else LEARN
        self.attend[idx] = self._choose_models(idx) if g.attend is None else g.attend
        self._err[idx] = 0.0
        self._copy_attended(idx)

    def _handle_events_in_order(self, t: int) -> None:
        """:meth:`_handle_events`, one agent after the other (embodiment changes)."""
        T, E = self.T, self.exposures
        for i, (mode, start, windows) in self._plan_now.items():
            if t < start or (t - start) % T:
                continue
            e = (t - start) // T
            if 0 < e <= windows:
                self._close_window(i, e - 1, mode)
            if t >= self._stage_end:
                continue
            if mode == SCRIPTED:
                self.mode[i] = SCRIPTED
                self.engine.reset([i])
                continue
            if self.turnover is not None:
                self._replace_due(np.array([i], dtype=np.int64), np.array([e]))
            self._window[i] = e
            exploit = self.protocol == "generational" and e == E
            s = self.specs[i]
            if s.schedule is not None:
                new = s.schedule.lengths_at(min(e, E - 1), s.lengths)
                if tuple(self.lengths[i, : len(new)]) != tuple(new):
                    self.lengths[i, : len(new)] = new
                    self.engine.set_lengths([i])
            if s.alice.synchronize or e == 0 or exploit:
                self.engine.reset([i])
            self.mode[i] = EXPLOIT if exploit else LEARN
            self.attend[i] = self._choose_model(i)
            self._err[i] = 0.0
            self._copy_attended(np.array([i], dtype=np.int64))

    # --- turnover -------------------------------------------------------------------------
    def _replace_due(self, idx: np.ndarray, es: np.ndarray) -> None:
        """Replace those of ``idx`` (opening windows ``es``) that turnover picked for them."""
        t = self.turnover
        for e in sorted(set(np.asarray(es).tolist())):
            if e == 0 or e % t.every or e >= self.exposures:
                continue
            victims, lengths = self._victims_at(e)
            sel = idx[(es == e) & np.isin(idx, victims)]
            if sel.size == 0:
                continue
            self.birth[sel] = e
            for i in sel.tolist():
                new = lengths.get(i)
                if new is not None and new != tuple(self.lengths[i, : self.n_joints[i]].tolist()):
                    self.lengths[i] = 0.0
                    self.lengths[i, : len(new)] = new
                    self.n_joints[i] = len(new)
                    self.specs[i] = replace(self.specs[i], lengths=new)
            self.engine.replace(sel)

    def _victims_at(self, e: int) -> tuple[np.ndarray, dict]:
        """Who is replaced at exposure ``e`` and newcomers' lengths (drawn once per ``e``)."""
        if e not in self._victims:
            t = self.turnover
            victims = turnover_victims(t, self._imitator_idx, self.birth, self.rng)
            lengths = {}
            if t.embodiment == "population":
                shares = np.array([share for _, share in t.embodiments], dtype=float)
                cum = np.cumsum(shares) / shares.sum()
                for i, u in zip(victims.tolist(), self.rng.random(len(victims)), strict=True):
                    k = min(int(np.searchsorted(cum, u, side="right")), len(cum) - 1)
                    lengths[i] = tuple(float(x) for x in t.embodiments[k][0])
            self._victims[e] = (victims, lengths)
        return self._victims[e]

    # --- model choice ---------------------------------------------------------------------
    def _classes_of(self, js: list[int]) -> np.ndarray:
        """Behaviour class of what each agent of ``js`` did in its last exposure.

        The tradition labels of the ``tradition`` column (:mod:`culture_sim.measures.traditions`); a
        demonstrator that has not performed yet counts with its seeded tradition, imitators
        with no exposure behind them form one class (they have only stood outstretched).
        """
        out = self._last_code[js].copy()
        for k, j in enumerate(js):
            if out[k] < 0 and j in self._seed_code:
                out[k] = self._seed_code[j]
        return out

    def _choose_biased(self, idx: np.ndarray) -> np.ndarray:
        """Model choice when some of ``idx`` use a rule other than ``weight``.

        One uniform of the run's stream per agent with several models, in agent order;
        what the rules read (classes, errors, prestige) is fixed before any draw, so the
        choice does not depend on the order of the agents.
        """
        idx = np.asarray(idx, dtype=np.int64)
        self._write_closed()  # the conformist rule reads the last tradition labels
        labels = None
        classed = [int(i) for i in idx if self.specs[i].transmission.reads_classes]
        if classed:
            js = sorted({j for i in classed for j in self._models[i].tolist()})
            labels = np.full(self.n_agents, -1, dtype=np.int64)
            labels[js] = self._classes_of(js)
        if any(self.specs[i].transmission.naive == "ignore" for i in classed):
            moved = labels.copy()  # an arm that never moved has not performed either
            moved[self._last_still] = -1
        out = np.full(len(idx), -1, dtype=np.int64)
        multi, probs = [], []
        for k, i in enumerate(idx.tolist()):
            models = self._models[i]
            if len(models) == 1:
                out[k] = models[0]
            if len(models) <= 1:
                continue
            t, m = self.specs[i].transmission, np.asarray(models)
            probs.append(
                choice_weights(
                    t,
                    self._weights[i],
                    labels=None
                    if labels is None
                    else (moved if t.naive == "ignore" else labels)[m],
                    prestige=self._prestige_of(t.prestige)[m] if t.choice == "prestige" else None,
                    errors=self._model_error[m],
                    payoffs=self._payoffs_of(t, labels[m]) if t.choice == "payoff" else None,
                )
            )
            multi.append(k)
        for k, p, u in zip(multi, probs, self.rng.random(len(multi)), strict=True):
            c = np.cumsum(p)
            pick = int(np.searchsorted(c / c[-1], u, side="right"))
            models = self._models[int(idx[k])]
            out[k] = models[min(pick, len(models) - 1)]
        return out

    def _payoffs_of(self, t, labels: np.ndarray) -> np.ndarray:
        """The payoff of each model's tradition (``default_payoff`` if it has not performed)."""
        names = self.labeller.names
        return np.array(
            [t.payoff_of(names[c]) if c >= 0 else t.default_payoff for c in labels.tolist()]
        )

    # --- ideal learners -------------------------------------------------------------------
    def _check_initial(self) -> None:
        """Initial behaviours: one exposure of the arm's own joints, in the action alphabet."""
        self._initial_label: dict[int, str] = {}
        for i, s in enumerate(self.specs):
            if s.initial is None:
                continue
            b = np.asarray(s.initial)
            if b.shape != (self.T, len(s.lengths)):
                raise ValueError(
                    f"agent {s.id}: an initial behaviour of {self.T} actions (one exposure) "
                    f"of {len(s.lengths)} joint changes each, got shape {b.shape}"
                )
            if not np.all(np.isin(b, (-self.step_deg, 0, self.step_deg))):
                raise ValueError(
                    f"agent {s.id}: initial behaviour values must be in "
                    f"{{-{self.step_deg}, 0, {self.step_deg}}}"
                )
            self._initial_label[i] = s.initial_label or s.id

    def _initial_seeds(self) -> list[tuple]:
        """The initial behaviours as seeded traditions: one per label, its first arm's."""
        taken = {self.specs[i].id for i in self.demonstrators}
        seeds = []
        for i, label in self._initial_label.items():
            if label not in taken:
                taken.add(label)
                seeds.append((label, self.specs[i].lengths, self.specs[i].initial))
        return seeds

    def _label_initials(self, seeds: list[tuple]) -> None:
        """Each initial behaviour's label: a demonstrator's (or an earlier seed's) if equal."""
        given = self.labeller.seed_label[len(self.demonstrators) :]
        label_of = {sd[0]: g for sd, g in zip(seeds, given, strict=True)}
        for i, label in self._initial_label.items():
            self._initial_label[i] = label_of.get(label, label)

    def _shown_by(self, j: int) -> tuple[tuple, np.ndarray]:
        """``(lengths, actions)`` of the behaviour arm ``j`` shows an ideal learner now.

        A scripted arm's script; else what it did in its last exposure (nothing, outstretched,
        if that was a previous occupant's, before turnover), or its initial behaviour.
        """
        s = self.specs[j]
        lengths = tuple(self.lengths[j, : self.n_joints[j]].tolist())
        if s.is_demonstrator or self._plan_now.get(j, (None,))[0] == SCRIPTED:
            return lengths, self.script[j]
        last = self._last_exposure[j]
        if last >= 0 and last >= self.birth[j]:
            return self.last_behaviours[s.id]
        if last < 0 and s.initial is not None:
            return s.lengths, s.initial
        return lengths, np.zeros((self.T, len(lengths)), dtype=np.int64)

    def _copy_attended(self, idx: np.ndarray) -> None:
        """Ideal learners among ``idx`` perform what they attend to (their own, exploiting)."""
        ideal = idx[self._ideal[idx]]
        if not ideal.size:
            return
        self._write_closed()  # they read the last behaviours
        for i in ideal.tolist():
            s = self.specs[i]
            j = i if self.mode[i] == EXPLOIT else int(self.attend[i])
            _, actions = self._shown_by(j)
            noise = s.transmission.noise
            u = self.rng.random((self.T, NOISE_UNIFORMS)) if noise > 0 and j != i else None
            self.script[i] = copied_behaviour(
                actions,
                int(self.n_joints[i]),
                self.step_deg,
                s.alice.correspondence,
                noise if u is not None else 0.0,
                u,
            )
            self.mode[i] = SCRIPTED

    def _choose_model(self, i: int) -> int:
        if self._biased[i]:
            return int(self._choose_biased(np.array([i]))[0])
        models = self._models[i]
        if len(models) == 1:
            return int(models[0])
        w = self._weights[i]
        k = int(np.searchsorted(np.cumsum(w) / w.sum(), self.rng.random(), side="right"))
        return int(models[min(k, len(models) - 1)])

    def _choose_models(self, idx: np.ndarray) -> np.ndarray:
        """:meth:`_choose_model` for ``idx`` in order: one draw per agent with several models.

        ``rng.random(k)`` gives the same numbers as ``k`` calls of ``rng.random()``, and
        ``searchsorted(c, u, side="right")`` on the non-decreasing cumulative weights ``c`` is
        the count of ``c <= u``.
        """
        if self._biased[idx].any():
            return self._choose_biased(idx)
        if not hasattr(self, "_csr_cw"):
            off = self._pred_off
            deg = np.diff(off)
            w = self._pred_w
            self._csr_ok = bool(np.all(np.isfinite(w)) and np.all(w >= 0))
            self._csr_deg, self._csr_off = deg, off[:-1]
            self._csr_models = self._pred_src
            self._csr_cw = np.zeros(len(w))
            if np.all(w == 1.0):  # (k + 1) / deg: exactly what the cumulative sums give
                rank = np.arange(len(w)) - np.repeat(off[:-1], deg)
                of = np.repeat(deg, deg)
                self._csr_cw[:] = np.where(of > 1, (rank + 1.0) / of, 0.0)
            else:  # by in-degree: numpy sums each row of a block as it sums the row alone
                for d in np.unique(deg[deg > 1]).tolist():
                    at = off[:-1][deg == d, None] + np.arange(d)
                    c = w[at]
                    self._csr_cw[at] = np.cumsum(c, axis=1) / c.sum(axis=1, keepdims=True)
        if not self._csr_ok:
            return np.array([self._choose_model(int(i)) for i in idx], dtype=np.int64)
        deg, off = self._csr_deg[idx], self._csr_off[idx]
        out = (
            np.where(deg >= 1, self._csr_models[np.minimum(off, len(self._csr_models) - 1)], -1)
            if len(self._csr_models)
            else np.full(len(idx), -1)
        )
        multi = deg > 1
        if multi.any():
            d, o = deg[multi], off[multi]
            u = self.rng.random(len(d))
            seg = np.repeat(np.arange(len(d)), d)
            pos = np.arange(int(d.sum())) - np.repeat(np.cumsum(d) - d, d)
            below = self._csr_cw[o[seg] + pos] <= u[seg]
            k = np.bincount(seg, weights=below, minlength=len(d)).astype(np.int64)
            out[multi] = self._csr_models[o + np.minimum(k, d - 1)]
        return out

    # --- stepping -----------------------------------------------------------------------
    def step(self) -> None:
        """Advance one tick, or to the end of the next exposure with ``step_by="exposure"``.

        After the last tick ``running`` is False and further steps do nothing (Mesa still
        counts them in ``steps``). :meth:`run` runs a whole experiment faster.

        Stepping tick by tick, the windows that end at tick ``t`` are closed (their exposures
        rows written, the DataCollector collected) as the model leaves tick ``t``, i.e. in the
        next step, so that the arms are seen in their last pose of the window first; the
        last ones, at the end of the run, in the last step. An exposure step closes them
        before it returns.
        """
        if self.step_by == "tick":
            self._advance(self.tick + 1)
        elif self._n_rounds_done < len(self.rounds):
            self._advance(self.rounds[self._n_rounds_done][0], settle=True)

    def run(self, *, keep_engine: bool = True, keep_graph: bool = True) -> RunResult:
        """Run every stage to the end and return the records.

        Args:
            keep_engine: ``False`` drops the engine (the arms' libraries and poses, the
                largest part of a large population's memory) once the last tick has run,
                before the records are made; the agents' library sizes and poses can no
                longer be read. What a batch run, which only writes the records, wants.
            keep_graph: ``False`` lets go of the observation graph before the first tick
                (:attr:`graph` becomes ``None``; the graph itself is not changed). The model
                read what it needs of it as arrays when it was built; networkx's dicts take
                about 0.75 KB an arm. What a batch run wants too.
        """
        if not keep_graph:
            self.graph = None
        self._advance(self.total_ticks)
        if not keep_engine:
            self.engine = None
        return self.result()

    def _advance(self, until: int, *, settle: bool = False) -> None:
        """Run to tick ``until``; ``settle``: also handle the window boundaries at ``until``.

        Handling them at the end of this call or at the start of the next performs the same
        operations in the same order (nothing else happens in between).
        """
        until = min(until, self.total_ticks)
        self._advance_to(until, settle)
        self._write_closed()  # between calls, the records are complete
        self.running = self.tick < self.total_ticks
        if not self.running and self._stage >= 0:
            # no window opens again: the open windows' buffers go before the results are made
            self._beh = self._seen = None

    def _advance_to(self, until: int, settle: bool) -> None:
        longest = max(1, self.max_block_cells // max(1, self.n_agents))
        while self.tick < until:
            if self._stage < 0 or self.tick >= self._stage_end:
                self._enter_stage(self._stage + 1)
            if self.tick in self._event_set and self._handled != (self._stage, self.tick):
                self._handle_at(self.tick)
            k = bisect.bisect_right(self._events, self.tick)  # the next event after tick
            t1 = min(self._events[k] if k < len(self._events) else until, until)
            t1 = min(t1, self.tick + longest)
            crossed = None
            if self._fused is not None and self._fused[0] <= self.tick < self._fused[1]:
                # the boundaries up to the next collection (or the stage's end) in one block
                t1 = min(until, self._fused[1], self.tick + longest)
                if self.collect:
                    r = bisect.bisect_right(self._round_ticks, self.tick)
                    if r < len(self._round_ticks):
                        t1 = min(t1, self._round_ticks[r])
                crossed = self._crossings(self.tick, t1)
            uniforms = self.rng.random((t1 - self.tick, self.n_uniforms))
            if crossed is None:
                block = self.engine.run(self.tick, t1, uniforms)
            else:
                block = self.engine.run(self.tick, t1, uniforms, bounds=crossed[0])
            self._record(self.tick, block, crossed)
            del block, uniforms, crossed  # before the next block is made (bounded, but large)
            self.tick = t1
            if self.tick == self._stage_end:
                self._handle_at(self.tick)
        if (
            settle
            and self._stage >= 0
            and self.tick in self._event_set
            and self._handled != (self._stage, self.tick)
        ):
            self._handle_at(self.tick)

    def _crossings(self, t0: int, t1: int) -> tuple[Bounds, np.ndarray] | None:
        """The window boundaries of ticks ``t0 + 1 .. t1 - 1``, for the engine.

        With each one's exposure (the window it opens); ``None`` when there are none. By
        tick, then agent: the order in which :meth:`_handle_events` handles them.
        """
        T, idx = self.T, self._plan_idx
        starts = self.start[idx]
        lo = (t0 - starts) // T + 1  # the first boundary after t0 (every agent has started)
        count = np.maximum((t1 - 1 - starts) // T - lo + 1, 0)
        total = int(count.sum())
        if total == 0:
            return None
        agent = np.repeat(idx, count)
        first = np.cumsum(count) - count
        e = np.repeat(lo, count) + np.arange(total) - np.repeat(first, count)
        tick = self.start[agent] + e * T - t0
        order = np.lexsort((agent, tick))
        agent, e, tick = agent[order], e[order], tick[order]
        return Bounds(tick, agent, self._resets[agent]), e

    def _close_crossed(self, t0: int, crossed, block: Block, ended) -> None:
        """Close the windows that ended inside a block (:meth:`_crossings`).

        As :meth:`_close_windows` would have at each boundary: one batch per boundary tick.
        """
        bounds, e = crossed
        closing = e <= self._plan_windows[bounds.agent]  # window e - 1 was recorded
        if not closing.any():
            return
        idx, es = bounds.agent[closing], e[closing] - 1
        tick = bounds.tick[closing]
        beh, seen, err = ended
        batch = self._closed_batch(
            idx,
            es,
            self._plan_mode[idx],
            (block.keys[closing], block.library_actions[closing]),
            err,
            t0 + tick - self.T,
            beh,
            seen if self.with_measures else None,
        )
        learn = self._plan_mode[bounds.agent] != SCRIPTED
        np.maximum.at(self._window, bounds.agent[learn], e[learn])
        if self._one_shape:  # the labeller may take them at once (see _write_closed)
            self._queue_closed([batch])
        else:
            cuts = (np.flatnonzero(np.diff(tick)) + 1).tolist()
            self._queue_closed(
                {k: None if v is None else v[lo:hi] for k, v in batch.items()}
                for lo, hi in itertools.pairwise([0, *cuts, len(idx)])
            )

    def _handle_at(self, t: int) -> None:
        """The window boundaries at tick ``t`` of this stage, then the collection due at ``t``."""
        self._handle_events(t)
        self._handled = (self._stage, t)
        r = self._round_at.get(t)
        if r is not None and r == self._n_rounds_done:
            self._collect_round(r)

    def _collect_round(self, r: int) -> None:
        """Set the model reporters for round ``r`` and collect (see :mod:`.collect`)."""
        self._n_rounds_done = r + 1
        if not self.collect:
            return
        self._write_closed()  # the reporters read the rows so far
        _, stage, e = self.rounds[r]
        self.reported_exposure = e
        self.reported_generation = stage + 1 if self.protocol == "generational" else None
        total, count = self._round_err[e]
        self.mean_error = float(total / count) if count else None
        done = self._imitator_idx[self._last_exposure[self._imitator_idx] >= 0]
        if done.size:
            # the share of imitators performing the most common tradition (docs/measures.md)
            codes = self._tradition[done, self._last_exposure[done]]
            self.majority_share = float(np.bincount(codes[codes >= 0]).max(initial=0) / done.size)
        else:
            self.majority_share = None
        last = [self.last_behaviours[self._ids[i]] for i in done.tolist()]
        if self.with_measures and last:  # as runs.csv's, over the behaviour classes
            labels = measures.behaviour_classes(last, step=self.step_deg)
            self.traditions = int(labels.max()) + 1
            self.consensus = measures.consensus(labels)
        else:
            self.traditions = self.consensus = None
        # Mesa keys agent records by model.steps (3.3) or model.time (3.5): key them by the
        # tick, or by the round number when stepping exposure by exposure (so that
        # mesa.batch_run finds the last round at steps - 1), whatever called _advance
        key = self.tick if self.step_by == "tick" else r
        saved = self.steps, getattr(self, "time", None)
        self.steps = key
        if saved[1] is not None:
            self.time = key
        try:
            self.datacollector.collect(self)
        finally:
            self.steps = saved[0]
            if saved[1] is not None and self.time != saved[1]:
                self.time = saved[1]

    def _record(self, t0: int, block: Block, crossed=None) -> None:
        """Fold a block's ticks into the open windows (and the tick table).

        ``crossed``: the window boundaries the engine performed inside the block
        (:meth:`_crossings`); the windows that ended there are closed here.
        """
        active = self._plan_idx[self.mode[self._plan_idx] != IDLE]
        if active.size == 0:
            return
        fold = getattr(self.engine, "fold", None)
        if fold is None or self.record_ticks:  # (the compiled fold needs neither)
            b = block.actions.shape[0]
            ticks = t0 + np.arange(b)
            start = self.start[active]
        if fold is not None:  # the compiled engine folds the block in one pass, same numbers
            ending = 0
            if crossed is not None:
                ending = int((crossed[1] <= self._plan_windows[crossed[0].agent]).sum())
            codes, ended = fold(
                t0,
                self.T,
                block,
                active,
                self._plan_windows,
                self._beh,
                self._seen,
                self._err,
                self._last_actions,
                self._imitator_idx,
                ending,
            )
            self._last_actions = block.actions[-1].copy()
            self._convergence.update(t0, codes)
            if crossed is not None:
                self._close_crossed(t0, crossed, block, ended)
                b = block.actions.shape[0]
                while (
                    self._n_rounds_done < len(self.rounds)
                    and t0 < self._round_ticks[self._n_rounds_done] < t0 + b
                ):  # rounds completed inside the block (nothing collects: see _advance_to)
                    self._n_rounds_done += 1
            if self.record_ticks:
                windows = self._plan_windows[active]
                live = (ticks[:, None] >= start[None, :]) & (
                    (ticks[:, None] - start[None, :]) // self.T < windows[None, :]
                )
                self._ticks_chunks.append((t0, active, live, block, start.copy()))
            return
        offset = (ticks[:, None] - start[None, :]) % self.T  # (B, A)
        windows = self._plan_windows[active]
        live = (ticks[:, None] >= start[None, :]) & (
            (ticks[:, None] - start[None, :]) // self.T < windows[None, :]
        )
        acts = block.actions[:, active]  # (B, A, nmax)
        prev = np.concatenate([self._last_actions[None], block.actions[:-1]])
        seen = prev[:, np.maximum(self.attend[active], 0)]
        rows = np.broadcast_to(active, offset.shape)
        self._beh[rows[live], offset[live]] = acts[live]
        self._seen[rows[live], offset[live]] = seen[live]
        err = np.where(np.isnan(block.errors[:, active]), 0.0, block.errors[:, active])
        err *= live[..., None]
        # tick by tick, so that a window's sum does not depend on how ticks fall into blocks
        acc = self._err[active]
        for k in range(b):
            acc += err[k]
        self._err[active] = acc
        self._last_actions = block.actions[-1].copy()
        codes = measures.action_codes(block.actions[:, self._imitator_idx], self.step_deg)
        self._convergence.update(t0, codes)
        if self.record_ticks:
            self._ticks_chunks.append((t0, active, live, block, start.copy()))

    def _close_windows(self, idx: np.ndarray, es: np.ndarray, modes: np.ndarray) -> None:
        """Close the windows of agents ``idx`` (in order) that ended with exposures ``es``.

        Only what the window leaves behind is taken here (its actions, what each agent saw,
        errors, library sizes, the model watched, births, and the lengths when they can
        change; a generational demonstration becomes the next generation's script at once).
        Everything made of it (the exposures rows, tradition labels, fidelity measures and
        the last-exposure values the reporters and biased choices read) waits in
        :attr:`_closed` until :meth:`_write_closed` writes many windows at once: at the
        latest when :meth:`_advance` returns, and before anything reads those values.
        """
        keys, acts = self.engine.library_counts(idx)
        beh = self._beh[idx]  # (A, T, nmax), a copy in the buffer's narrow dtype
        es = np.asarray(es, dtype=np.int64)
        if self.protocol == "generational":
            for k in np.flatnonzero(es == self.exposures).tolist():
                self.script[int(idx[k])] = beh[k, :, : self.n_joints[idx[k]]].astype(np.int64)
        closed = self._closed_batch(
            idx,
            es,
            modes,
            (keys, acts),
            self._err[idx],
            np.full(len(idx), self.tick - self.T),
            beh,
            self._seen[idx] if self.with_measures else None,
        )
        if self._embodiments_change:  # as they were in the window
            att = np.maximum(closed["att"], 0)
            closed["nj"] = self.n_joints[idx]
            closed["lengths"] = self.lengths[idx]
            closed["model_nj"] = self.n_joints[att]
            closed["model_lengths"] = self.lengths[att]
        self._queue_closed([closed])

    def _closed_batch(self, idx, es, modes, library, err, start, beh, seen) -> dict:
        """Closed windows of agents ``idx`` as :meth:`_write_closed` reads them.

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
            "att": self.attend[idx],
            "err": err,
            "births": self.birth[idx],
            "start": start,
            "beh": beh,
            "seen": seen,
        }

    def _queue_closed(self, batches) -> None:
        """Queue closed-window batches for :meth:`_write_closed`; write once enough wait."""
        for batch in batches:
            self._closed.append(batch)
            self._closed_cells += batch["beh"].size
        if self._closed_cells >= self.max_closed_cells:
            self._write_closed()

    def _write_closed(self) -> None:
        """Write the windows waiting in :attr:`_closed`: exposures rows, labels, fidelity.

        The same rows, in the same order, as writing each batch of windows when it closed:
        the rows of one window do not depend on another's, except through the tradition
        labeller, which sees the same batches unless merging them cannot change a label
        (:meth:`_labels_of`).
        """
        if not self._closed:
            return
        chunks, self._closed, self._closed_cells = self._closed, [], 0
        c = (
            dict(chunks[0])  # (one batch, e.g. a population's: no second copy of its arrays)
            if len(chunks) == 1
            else {
                k: None if chunks[0][k] is None else np.concatenate([ch[k] for ch in chunks])
                for k in chunks[0]
            }
        )
        idx, es, beh, att = c["idx"], c["es"], c["beh"], c["att"]
        if not self._embodiments_change:
            model = np.maximum(att, 0)
            c["nj"], c["lengths"] = self.n_joints[idx], self.lengths[idx]
            c["model_nj"], c["model_lengths"] = self.n_joints[model], self.lengths[model]
        nj = c["nj"]
        c["model_nj"] = np.where(att >= 0, c["model_nj"], 0)
        learned = (c["modes"] != SCRIPTED) & ~self._ideal[idx]
        err = c["err"] / self.T
        n = len(idx)
        # an agent may close several windows here: its last one is the last in the order
        _, back = np.unique(idx[::-1], return_index=True)
        last = n - 1 - back
        li = idx[last]
        mine = np.flatnonzero(learned)  # what the success rule reads: the last learned window
        _, back = np.unique(idx[mine][::-1], return_index=True)
        mine = mine[len(mine) - 1 - back]
        self._model_error[idx[mine]] = err[mine, 0]
        self._last_exposure[li] = es[last]
        self._last_error[li] = np.where(learned[last], err[last, 0], np.nan)
        self._last_keys[li] = np.where(learned[last], c["keys"][last], -1)
        self._last_model[li] = att[last]
        if learned.any():
            np.add.at(self._round_err[:, 0], es[learned], err[learned, 0])
            np.add.at(self._round_err[:, 1], es[learned], 1)
        self._window_start[idx, es] = c["start"]
        self._attended[idx, es] = att
        self._births[idx, es] = c["births"]
        # distinct actions: one base-3 code per row over the agent's own joints
        tick_codes, distinct = window_codes(beh, nj, self.step_deg)  # (A, T), for traditions
        specs, ids = self.specs, self._ids
        idx_l, nj_l, es_l, att_l = idx.tolist(), nj.tolist(), es.tolist(), att.tolist()
        shared = self._lengths_shared
        lengths = [tuple(row[:k]) for row, k in zip(c["lengths"].tolist(), nj_l, strict=True)]
        lengths = [shared.get(x) or shared.setdefault(x, (x, _lengths_text(x))) for x in lengths]
        learned_l = learned.tolist()
        table = self.datacollector.tables["exposures"]
        table["agent"].extend(ids[i] for i in idx_l)
        table["generation"].extend(self.generation[i] for i in idx_l)
        table["model"].extend(None if j < 0 else ids[j] for j in att_l)
        table["role"].extend(
            "demonstrator" if specs[i].is_demonstrator else "imitator" for i in idx_l
        )
        table["n_joints"].extend(nj_l)
        table["lengths"].extend(text for _, text in lengths)
        lengths = [x for x, _ in lengths]
        table["exposure"].extend(es_l)
        err = err.tolist()
        for col, name in enumerate(("error", "error_action", "error_state", "error_effect")):
            table[name].extend(r[col] if ok else None for r, ok in zip(err, learned_l, strict=True))
        for name, values in (("library_keys", c["keys"]), ("library_actions", c["acts"])):
            table[name].extend(
                v if ok else None for v, ok in zip(values.tolist(), learned_l, strict=True)
            )
        table["distinct_actions"].extend(distinct.tolist())
        births = c["births"].tolist()
        table["birth"].extend(births)
        table["age"].extend(e - b for e, b in zip(es_l, births, strict=True))
        table["majority_share"].extend([None] * n)  # known once every imitator closed it
        fidelity_columns = list(measures.FIDELITY_COLUMNS)
        if self.with_measures:  # one compiled pass over the windows
            origin = self._origin[idx]
            demos, at = np.unique(origin[origin >= 0], return_inverse=True)
            origin_of = np.full(n, -1, dtype=np.int64)
            origin_of[origin >= 0] = at
            demos = demos.tolist()
            origins = [(specs[j].lengths, specs[j].behaviour) for j in demos]
            for rows in self._row_chunks(n):  # rows are independent: bounded temporaries
                cols = measures.fidelity_columns(
                    beh[rows],
                    nj[rows],
                    c["lengths"][rows],
                    c["seen"][rows],
                    c["model_nj"][rows],
                    c["model_lengths"][rows],
                    origin_of[rows],
                    origins,
                    self.step_deg,
                )
                for col in fidelity_columns:
                    table[col].extend(cols[col])
            phase = self._phase_identities(origin, nj, tick_codes)
            self.last_phase_identity[li] = phase[last]
            table["phase_identity_to_origin"].extend(
                [None if v != v else v for v in phase.tolist()]
            )
        else:
            for col in [*fidelity_columns, "phase_identity_to_origin"]:
                table[col].extend([None] * n)
        sizes = [len(ch["idx"]) for ch in chunks]
        labels, acquired = self._labels_of(idx, beh, nj, c["lengths"], tick_codes, sizes)
        self._tradition[idx, es] = labels
        self._acquired[idx, es] = [bool(a) for a in acquired]
        self._last_code[li] = labels[last]
        self._last_still[li] = ~self._is_demo[li] & ~beh[last].any(axis=(1, 2))
        self._last_distinct[li] = distinct[last]
        names = self.labeller.names
        table["distance"].extend(self.generation[i] for i in idx_l)
        table["tradition"].extend(names[code] for code in labels.tolist())
        table["acquired"].extend(acquired)
        self.last_behaviours.record(idx, beh, lengths, last)

    def _phase_identities(self, origin, nj, tick_codes) -> np.ndarray:
        """``phase_identity_to_origin`` of written windows (nan: no origin of their joints).

        ``origin``: each window's origin demonstrator (-1: none); ``tick_codes``: the
        windows' action codes over their own joints (:func:`window_codes`).
        """
        demos, at = np.unique(origin[origin >= 0], return_inverse=True)
        scripts = [np.asarray(self.specs[j].behaviour, dtype=np.int64) for j in demos.tolist()]
        refs = [window_codes(a[None], [a.shape[1]], self.step_deg)[0][0] for a in scripts]
        ref_joints = np.array([a.shape[1] for a in scripts], dtype=np.int64)
        which = np.full(len(origin), -1, dtype=np.int64)
        which[origin >= 0] = at
        if len(scripts):  # another joint count: does not apply
            which[(which >= 0) & (ref_joints[np.maximum(which, 0)] != nj)] = -1
        return acquisitions.phase_identity(tick_codes, refs, which)

    #: Window cells (rows x ticks x joints) whose measures are computed at once when many
    #: windows are written (bounds the temporaries of a large population's batch).
    rows_chunk_cells = 1 << 19

    def _row_chunks(self, n: int) -> list[slice]:
        """Slices of ``n`` written windows, :attr:`rows_chunk_cells` cells at a time."""
        step = max(1, self.rows_chunk_cells // max(1, self.T * self.n_max))
        return [slice(lo, min(n, lo + step)) for lo in range(0, n, step)]

    def _labels_of(self, idx, beh, nj, lengths, tick_codes, sizes) -> tuple[np.ndarray, list]:
        """Tradition codes and acquisition (``None``: demonstrators) of written windows.

        ``sizes``: the batches the windows closed in, in order. The labeller's emergent
        classes depend on the batches only where arms of several joint counts are labelled;
        with one joint count, one call over all batches gives the codes of one call per
        batch, so the batches are merged.
        """
        n = len(idx)
        demo = self._is_demo[idx]
        codes = np.full(n, -1, dtype=np.int64)
        acquired: list = [None] * n
        bounds = np.cumsum([0, *sizes])
        spans = [(0, n)] if self._one_shape else list(itertools.pairwise(bounds.tolist()))
        for lo, hi in spans:
            imit = lo + np.flatnonzero(~demo[lo:hi])
            if imit.size:
                # no demonstrator among them (most batches): views, not copies of the rows
                rows = slice(lo, hi) if imit.size == hi - lo else imit
                got, acq = self.labeller.label_codes(
                    beh[rows], nj[rows], lengths[rows], tick_codes[rows]
                )
                codes[rows] = got
                for k, a in zip(imit.tolist(), acq.tolist(), strict=True):
                    acquired[k] = a
        for k in np.flatnonzero(demo).tolist():
            codes[k] = self._seed_code[int(idx[k])]
        return codes, acquired

    def _majorities(self) -> dict[int, tuple[float, int, int]]:
        """``(majority_share, its tradition code, earliest birth)`` per complete exposure.

        Over the imitators, for each exposure every imitator has recorded.
        """
        imit = self._imitator_idx
        out: dict[int, tuple[float, int, int]] = {}
        if imit.size == 0:
            return out
        X = self._final_exposure() + 1
        es = np.flatnonzero((self._window_start[imit, :X] >= 0).all(axis=0))
        if es.size == 0:
            return out
        codes = self._tradition[imit][:, es]  # (imitators, exposures), codes >= 0
        K = int(codes.max()) + 1
        counts = np.bincount(
            (codes + K * np.arange(len(es))[None, :]).ravel(), minlength=K * len(es)
        ).reshape(len(es), K)
        top = np.argmax(counts, axis=1)  # ties: the label seen first
        # measures.consensus: the largest class's share (never below 1 / imitators)
        share = counts.max(axis=1) / len(imit)
        births = self._births[imit][:, es].min(axis=0)
        for e, m, c, b in zip(
            es.tolist(), share.tolist(), top.tolist(), births.tolist(), strict=True
        ):
            out[e] = (m, c, b)
        return out

    def _close_window(self, i: int, e: int, mode: int) -> None:
        self._close_windows(np.array([i], dtype=np.int64), np.array([e]), np.array([mode]))

    @property
    def _origin(self) -> np.ndarray:
        """Each agent's origin demonstrator (-1: none, and for demonstrators).

        The nearest demonstrator upstream (ties: the first in agent order), found with the
        generations (:meth:`_bfs`).
        """
        return self._origins

    # --- results ------------------------------------------------------------------------
    def result(self) -> RunResult:
        """The records of the run so far."""
        self._write_closed()
        table = self.datacollector.tables["exposures"]
        majorities = self._majorities()
        share = {e: m[0] for e, m in majorities.items()}
        # the table's columns, no dict per row; copies while the model may still add rows
        columns = {c: list(table[c]) if self.running else table[c] for c in EXPOSURE_COLUMNS}
        columns["majority_share"] = list(map(share.get, columns["exposure"]))
        rows = ColumnRows(columns)
        stable = self._convergence.ticks[self.stable_for * self.T]
        summary = {
            "n_agents": self.n_agents,
            "n_edges": len(self._src),
            # kept for compatibility: the same as stable_tick (docs/measures.md)
            "converged_tick": stable,
            "stable_tick": stable,
        }
        tables = self._diffusion(summary)
        # a run that is over records nothing more: its last behaviours need no copy
        last = self.last_behaviours.copy() if self.running else self.last_behaviours
        summary.update(
            measures.emergence(
                _Behaviours(
                    last, [s.id for s in self.specs if not s.is_demonstrator and s.id in last]
                )
                if self.with_measures
                else []
            )
        )
        es = sorted(majorities)
        summary["majority_share"] = majorities[es[-1]][0] if es else None
        summary["tradition_survival"] = None
        if self.turnover is not None and es:
            final = majorities[es[-1]][1]
            carried = [bool((self._tradition[self._imitator_idx, e] == final).any()) for e in es]
            summary["tradition_survival"] = measures.tradition_survival(
                es, carried, [majorities[e][2] for e in es]
            )
        return RunResult(rows, summary, self._tick_table(), last, tables)

    def _final_exposure(self) -> int:
        """The exposure whose behaviour a run ends with (generational: the demonstration)."""
        return self.exposures if self.protocol == "generational" else self.exposures - 1

    def _diffusion(self, summary: dict) -> dict[str, list[dict]]:
        """The diffusion measures (into ``summary``) and the run's diffusion tables."""
        imit = self._imitator_idx
        X = self._final_exposure() + 1
        codes = self._tradition[imit, :X]
        acquired = self._acquired[imit, :X]
        dist = np.array([np.nan if g is None else g for g in self.generation], dtype=float)
        e = diffusion.consensus_exposure(codes, self._component[imit], self.stable_for)
        if e is None or (self._window_start[imit, e] < 0).any():
            summary["consensus_tick"] = None
        else:
            summary["consensus_tick"] = int(self._window_start[imit, e].max())
        reached = ~np.isnan(dist[imit])
        summary.update(diffusion.spread(acquired, reached, dist[imit], X - 1))
        summary["t50_acquired"] = acquisitions.t50_acquired(acquired, reached, X - 1)
        names = self.labeller.names
        seeded = list(range(len(self.labeller.traditions)))  # their codes
        reach = self._reach()[:, imit]
        adopters, reachable = diffusion.diffusion_curves(codes, acquired, seeded, reach)
        curve = [
            {
                "exposure": x,
                "tradition": t,
                "adopters": int(adopters[k, x]),
                "reachable": int(reachable[k]),
                "share": float(adopters[k, x] / reachable[k]) if reachable[k] else None,
            }
            for k, t in enumerate(self.labeller.traditions)
            for x in range(X)
        ]
        table = self.datacollector.tables["exposures"]
        final = (np.asarray(table["role"]) == "imitator") & (np.asarray(table["exposure"]) == X - 1)
        rows_final = np.nonzero(final)[0].tolist()
        agent_rows = np.array([self.index[table["agent"][r]] for r in rows_final], dtype=np.int64)
        values = {
            c: np.array([table[c][r] for r in rows_final], dtype=float)  # None -> nan
            for c in diffusion.FIDELITY_MEANS
        }
        got = np.array([bool(table["acquired"][r]) for r in rows_final], dtype=bool)
        by_distance = diffusion.fidelity_by_distance(dist[agent_rows], values, got)
        # who learned from whom: the model's label in the same exposure (generational: the
        # demonstration it watched); a demonstrator's is its tradition
        att = self._attended[imit, :X]
        recorded = self._window_start[imit, :X] >= 0
        a_i, a_e = np.nonzero(recorded & (att >= 0))
        model = att[a_i, a_e]
        model_e = (
            np.full_like(a_e, self._final_exposure()) if self.protocol == "generational" else a_e
        )
        model_code = self._tradition[model, model_e]
        seed_code = self._seed_codes()
        model_code = np.where(seed_code[model] >= 0, seed_code[model], model_code)
        own = codes[a_i, a_e]
        ids = self._ids
        # a row per imitator x exposure: kept as columns (a dict per row would cost more
        # than the columns, see rows.py)
        transmission = ColumnRows(
            {
                "agent": [ids[i] for i in imit[a_i].tolist()],
                "exposure": a_e.tolist(),
                "model": [ids[j] for j in model.tolist()],
                "tradition": [names[c] for c in own.tolist()],
                "model_tradition": [names[mc] if mc >= 0 else None for mc in model_code.tolist()],
                "same_class": (own == model_code).tolist(),
            }
        )
        return {
            "diffusion": curve,
            "fidelity_by_distance": by_distance,
            "transmission": transmission,
            "acquisitions": self._acquisitions(dist),
            "traditions": ColumnRows(acquisitions.tradition_rows(codes, names, len(seeded))),
        }

    def _seed_codes(self) -> np.ndarray:
        """``(n,)``: the tradition code each demonstrator performs (-1: an imitator)."""
        seed_code = np.full(self.n_agents, -1, dtype=np.int64)
        for j, c in self._seed_code.items():
            seed_code[j] = c
        return seed_code

    def _acquisitions(self, dist: np.ndarray) -> ColumnRows:
        """``acquisitions.csv``'s rows: per imitator, when it first acquired, from whom.

        ``dist``: every agent's distance from the nearest demonstrator (nan: none). The
        exposure an imitator watched its source in is its own (generational: the source's
        demonstration).
        """
        imit, n = self._imitator_idx, self.n_agents
        X = self._final_exposure() + 1
        first_i, source_i = acquisitions.first_sources(
            self._acquired[imit, :X], self._attended[imit, :X]
        )
        got = ~np.isnan(first_i)
        first = np.full(n, np.nan)
        first[imit] = first_i
        source = np.full(n, -1, dtype=np.int64)
        source[imit] = source_i
        tradition = np.full(n, -1, dtype=np.int64)
        tradition[imit[got]] = self._tradition[imit[got], first_i[got].astype(np.int64)]
        if self.protocol == "generational":
            watched = np.full(n, X - 1, dtype=np.int64)
        else:
            watched = np.where(np.isnan(first), 0, first).astype(np.int64)
        seed_code = self._seed_codes()
        valid = acquisitions.valid_links(
            source, watched, tradition, self._tradition[:, :X], self._acquired[:, :X], seed_code
        )
        lengths = acquisitions.path_lengths(source, valid, seed_code >= 0)[imit]
        ids, names = self._ids, self.labeller.names

        def ints(x):
            return [None if v != v else int(v) for v in x.tolist()]

        has = source_i >= 0
        src_dist = np.where(has, dist[np.maximum(source_i, 0)], np.nan)
        return ColumnRows(
            {
                "agent": [ids[i] for i in imit.tolist()],
                "first_exposure": ints(first_i),
                "source": [ids[j] if j >= 0 else None for j in source_i.tolist()],
                "source_distance": ints(src_dist),
                "path_length": ints(lengths),
                "distance": ints(dist[imit]),
                "tradition": [names[c] if c >= 0 else None for c in tradition[imit].tolist()],
            }
        )

    @property
    def _component(self) -> np.ndarray:
        """Weakly connected component of each agent (computed once)."""
        if not hasattr(self, "_components"):
            # union-find over the edges: a component's root is its first member, and the
            # components are numbered in that order (as networkx finds them)
            parent = np.arange(self.n_agents, dtype=np.int64)
            measures.unite_nb(parent, np.stack([self._src, self._dst], axis=1))
            self._components = np.unique(measures.roots_nb(parent), return_inverse=True)[1]
        return self._components

    def _reach(self) -> np.ndarray:
        """``(K, n)``: whether seeded tradition ``k`` can reach each agent along the graph."""
        K = len(self.labeller.traditions)
        out = np.zeros((K, self.n_agents), dtype=bool)
        if K == 1:  # one tradition reaches whom some demonstrator reaches
            out[0] = np.array([g is not None and g > 0 for g in self.generation])
            return out
        from scipy.sparse import csr_matrix  # here: 0.2 s of import that one tradition skips
        from scipy.sparse.csgraph import breadth_first_order

        n = self.n_agents
        adj = csr_matrix((np.ones(len(self._src)), (self._src, self._dst)), shape=(n, n))
        for j, k in self._seed_code.items():
            out[k, breadth_first_order(adj, j, directed=True, return_predecessors=False)] = True
        for j in self.demonstrators:  # a demonstrator is not reached by itself
            out[:, j] = False
        return out

    def _tick_table(self) -> dict | None:
        """The per-tick table: a row per agent and tick it was live, in the order recorded.

        Columns ``agent, exposure, tick, action, state, tip_x, tip_y, error`` of Python
        values; ``action`` and ``state`` as text (``15|-15|0``, the agent's joint count at
        the end of the run), ``error`` ``None`` when the agent did not imitate. Made from the
        recorded blocks with numpy; each distinct action or state is made text once (a run
        repeats few of them).
        """
        if not self.record_ticks:
            return None
        names = ("agent", "exposure", "tick", "action", "state", "tip_x", "tip_y", "error")
        if not self._ticks_chunks:
            return {k: [] for k in names}
        parts: dict[str, list] = {k: [] for k in ("i", "t", "e", "act", "st", "tip", "err")}
        for t0, active, live, block, starts in self._ticks_chunks:
            k, a = np.nonzero(live)  # tick by tick, the active agents in order
            i = active[a]
            t = t0 + k
            parts["i"].append(i)
            parts["t"].append(t)
            parts["e"].append((t - starts[a]) // self.T)
            parts["act"].append(block.actions[k, i])
            parts["st"].append(block.states[k, i])
            parts["tip"].append(block.tips[k, i])
            parts["err"].append(block.errors[k, i, 0])
        i, t, e, act, st, tip, err = (np.concatenate(parts[k]) for k in parts)
        ids = np.array([s.id for s in self.specs], dtype=object)
        error = err.astype(object)
        error[np.isnan(err)] = None
        return {
            "agent": ids[i].tolist(),
            "exposure": e.tolist(),
            "tick": t.tolist(),
            "action": self._vector_texts(act, self.n_joints[i]),
            "state": self._vector_texts(st, self.n_joints[i]),
            "tip_x": tip[:, 0].tolist(),
            "tip_y": tip[:, 1].tolist(),
            "error": error.tolist(),
        }

    @staticmethod
    def _vector_texts(values: np.ndarray, nj: np.ndarray) -> list[str]:
        """``"|".join`` of the first ``nj[r]`` integers of each row ``r`` of ``values``."""
        out = np.empty(len(values), dtype=object)
        for n in np.unique(nj).tolist():
            rows = nj == n
            v = values[rows, :n].astype(np.int64)
            lo = int(v.min(initial=0))
            span = int(v.max(initial=0)) - lo + 1
            if span**n < 2**62:  # each row as one integer: a 1-d sort, not a sort of rows
                code = (v - lo) @ (span ** np.arange(n, dtype=np.int64))
                _, first, which = np.unique(code, return_index=True, return_inverse=True)
                distinct = v[first]
            else:
                distinct, which = np.unique(v, axis=0, return_inverse=True)
            texts = np.array(["|".join(map(str, r)) for r in distinct.tolist()], dtype=object)
            out[rows] = texts[which.reshape(-1)]
        return out.tolist()
