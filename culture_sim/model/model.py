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

The model tells the story of a run; its collaborators do one job each: the graph's arrays
(:mod:`.graph`), the arms (:mod:`.population`), the stages and windows (:mod:`.schedule`),
whom each learner watches (:mod:`.attention`), the open windows (:mod:`.windows`), the
exposures rows (:mod:`.recorder`) and the results (:mod:`.results`).

Typical use::

    model = CultureModel(specs, graph, exposures=10, rng=7)
    result = model.run()
    result.exposures   # one dict per agent x exposure (the columns of exposures.csv)
"""

from __future__ import annotations

import bisect
from collections.abc import Sequence

import mesa
import networkx as nx

from ..engine import IDLE, SCRIPTED, EngineArrays, make_engine
from ..measures.traditions import ACQUIRED_DISPARITY, ACQUIRED_IDENTITY, STABLE_FOR
from .agents import AgentSpec, ArmAgent
from .attention import Attention, Turnover
from .boundaries import Boundaries
from .collect import AGENT_REPORTERS, MODEL_REPORTERS, round_values
from .graph import ObservationGraph, generations, observation_graph
from .population import (
    check_ids,
    check_specs,
    controls,
    exposure_ticks,
    population,
    traditions,
)
from .recorder import Recorder
from .results import EXPOSURE_COLUMNS, FLOAT_COLUMNS, Results, RunResult
from .rows import FloatColumn
from .schedule import Schedule, Stage
from .ticks import tick_table
from .transmission import TurnoverSettings
from .windows import OpenWindows

__all__ = ["CultureModel", "RunResult", "EXPOSURE_COLUMNS"]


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
    #: Let an engine that can (the compiled one) perform the window boundaries that only
    #: restart arms inside a block, so that one kernel call covers many windows
    #: (:meth:`.Stage.crossings`); ``False``: one block per window, the boundaries handled here.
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
        self.with_measures, self.step_by, self.protocol = bool(measures), step_by, protocol
        self.exposures, self.step_deg = int(exposures), int(step)
        self.max_period, self.turnover, self.collect = int(max_period), turnover, bool(collect)
        self._check_settings(acquired_identity, acquired_disparity, stable_for)
        self.stable_for = int(stable_for)
        # the arms on their graph, and the traditions their behaviours seed
        self._place_arms(list(agents), graph, ticks_per_exposure)
        self.seeded = traditions(self.pop, acquired_identity, acquired_disparity)
        self.labeller = self.seeded.labeller
        self._set_up_recording(record_ticks)
        self._set_up_arms(engine)
        self._set_up_schedule()

    # --- set-up -----------------------------------------------------------------------
    def _set_up_recording(self, record_ticks: bool) -> None:
        """What records the run, and who chooses whom to watch when windows turn."""
        self.windows = OpenWindows(self.pop, self.max_period, self.stable_for, record_ticks)
        self.datacollector = self._data_collector()
        self.recorder = self._recorder()
        self.last_behaviours = self.recorder.last_behaviours
        self.last_phase_identity = self.recorder.latest.phase_identity
        self.attention = Attention(
            self.pop, self.network, self.graph, self.seeded, self.recorder, self.ctl, self.rng
        )
        turnover = self.turnover
        renewal = None if turnover is None else Turnover(turnover, self.pop, self.rng)
        self.boundaries = Boundaries(
            self.pop, self.ctl, self.attention, self.recorder, self.windows, renewal
        )

    def _set_up_arms(self, engine: str) -> None:
        """The arms as Mesa agents, stepped by the engine; the model reporters' values."""
        self._agent_seed = int(self.rng.integers(2**63))
        self.arms = [ArmAgent(self, s, i) for i, s in enumerate(self.specs)]
        for a in self.arms:
            a.generation = self.generation[a.index]
        self.engine = self._make_engine(engine)
        self.reported_exposure: int | None = None  # the model reporters (before any round)
        self.reported_generation: int | None = None
        self.mean_error = self.traditions = self.consensus = self.majority_share = None

    def _set_up_schedule(self) -> None:
        """The schedule of the run, and what it leaves."""
        self.schedule = Schedule(self.pop, self.graph)
        self.stages, self.total_ticks = self.schedule.stages, self.schedule.total_ticks
        self.rounds = self.schedule.rounds
        self.results = Results(
            self.pop,
            self.network,
            self.seeded,
            self.recorder,
            self.windows.convergence,
            self.stable_for,
        )
        self.tick, self.stage = 0, None
        self._n_rounds_done, self._handled = 0, None

    def _check_settings(self, acquired_identity, acquired_disparity, stable_for) -> None:
        if self.step_by not in ("tick", "exposure"):
            raise ValueError(f"step_by must be 'tick' or 'exposure', got {self.step_by!r}")
        if self.protocol not in ("concurrent", "generational"):
            raise ValueError(
                f"protocol must be 'concurrent' or 'generational', got {self.protocol!r}"
            )
        if self.exposures < 1:
            raise ValueError(f"exposures must be >= 1, got {self.exposures}")
        if self.turnover is not None and self.protocol == "generational":
            raise ValueError(
                "turnover needs the concurrent protocol: a generational chain's generations "
                "learn one after the other, so there is no population to renew"
            )
        for name, v in (
            ("acquired_identity", acquired_identity),
            ("acquired_disparity", acquired_disparity),
        ):
            if not 0.0 <= float(v) <= 1.0:
                raise ValueError(f"{name} must be in [0, 1], got {v}")
        if int(stable_for) < 1:
            raise ValueError(f"stable_for must be >= 1, got {stable_for}")

    def _place_arms(self, specs: list[AgentSpec], graph, ticks_per_exposure: int) -> None:
        """The arms checked on their observation graph, their arrays and the engine's."""
        self.specs = specs
        ids = check_ids(specs)
        self.graph = observation_graph(graph, ids)
        self.network = ObservationGraph(self.graph, {a: i for i, a in enumerate(ids)})
        check_specs(specs, self.network.in_degree(), self.step_deg, self.exposures)
        demos = [i for i, s in enumerate(specs) if s.is_demonstrator]
        self.T = exposure_ticks(specs, demos, ticks_per_exposure)
        gens = generations(self.network, self.graph, ids, demos, self.protocol)
        pop = population(
            specs, ids, self.protocol, self.T, self.step_deg, self.exposures, self.turnover, gens
        )
        self.pop, self.ctl = pop, controls(pop, self.turnover)
        # the same arrays under the model's public names
        self.index, self.n_agents, self.generation = pop.index, pop.n_agents, pop.generation
        self.n_joints, self.n_max, self.lengths = pop.n_joints, pop.n_max, pop.lengths
        self.demonstrators, self.birth = pop.demonstrators, pop.birth
        ctl = self.ctl
        self.mode, self.attend, self.start = ctl.mode, ctl.attend, ctl.start
        self.script, self.u_offset, self.noise = ctl.script, ctl.u_offset, ctl.noise
        self.noise_offset = ctl.noise_offset
        self.n_uniforms = ctl.n_uniforms

    def _data_collector(self) -> mesa.DataCollector:
        dc = mesa.DataCollector(
            model_reporters=dict(MODEL_REPORTERS) if self.collect else None,
            agent_reporters=dict(AGENT_REPORTERS) if self.collect else None,
            tables={"exposures": EXPOSURE_COLUMNS},
        )
        # the float columns (a quarter of a list's memory; they read as the lists would)
        table = dc.tables["exposures"]
        for c in FLOAT_COLUMNS:
            table[c] = FloatColumn(table[c])
        return dc

    def _recorder(self) -> Recorder:
        turnover, specs = self.turnover, self.specs
        shapes = {len(s.lengths) for s in specs if not s.is_demonstrator}
        if turnover is not None and turnover.embodiment == "population":
            shapes |= {len(lengths) for lengths, _ in turnover.embodiments}
        return Recorder(
            self.pop,
            self.seeded,
            self.windows,
            self.datacollector.tables["exposures"],
            self.ctl,
            with_measures=self.with_measures,
            # arms' lengths or joint counts may change during the run
            embodiments_change=turnover is not None or any(s.schedule is not None for s in specs),
            one_shape=len(shapes) <= 1,
        )

    def _make_engine(self, engine: str):
        ctl = self.ctl
        self.engine_arrays = EngineArrays(
            step=self.step_deg,
            n_joints=self.n_joints,
            lengths=self.lengths,
            mode=ctl.mode,
            attend=ctl.attend,
            start=ctl.start,
            u_offset=ctl.u_offset,
            script=ctl.script,
            settings=[None if s.is_demonstrator or s.is_ideal else s.alice for s in self.specs],
            agent_seed=self._agent_seed,
            noise=ctl.noise,
            noise_offset=ctl.noise_offset,
            ticks_per_exposure=self.T,
            known=[None if s.is_ideal else s.initial for s in self.specs],
        )
        return make_engine(engine, self.engine_arrays)

    @property
    def max_closed_cells(self) -> int:
        """Most window cells (agent-ticks x joints) closed but not yet written."""
        return self.recorder.max_closed_cells

    @max_closed_cells.setter
    def max_closed_cells(self, cells: int) -> None:
        self.recorder.max_closed_cells = cells

    @property
    def record_ticks(self) -> bool:
        """Keep the per-tick table (:attr:`RunResult.ticks`); may be set before the first tick."""
        return self.windows.record_ticks

    @record_ticks.setter
    def record_ticks(self, keep: bool) -> None:
        self.windows.record_ticks = bool(keep)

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

    def result(self) -> RunResult:
        """The records of the run so far."""
        self.recorder.write_closed()
        ticks = None
        if self.record_ticks:
            ticks = tick_table(self.windows.ticks_chunks, self.pop.ids, self.n_joints, self.T)
        return self.results.run_result(self.running, self.with_measures, self.turnover, ticks)

    def _advance(self, until: int, *, settle: bool = False) -> None:
        """Run to tick ``until``; ``settle``: also handle the window boundaries at ``until``.

        Handling them at the end of this call or at the start of the next performs the same
        operations in the same order (nothing else happens in between). Between calls, the
        records are complete.
        """
        until = min(until, self.total_ticks)
        longest = max(1, self.max_block_cells // max(1, self.n_agents))
        while self.tick < until:
            if self.stage is None or self.tick >= self.stage.end:
                self._enter_stage(0 if self.stage is None else self.stage.k + 1)
            if self._due(self.tick):
                self._handle_at(self.tick)
            self._run_block(until, longest)
            if self.tick == self.stage.end:
                self._handle_at(self.tick)
        if settle and self.stage is not None and self._due(self.tick):
            self._handle_at(self.tick)
        self.recorder.write_closed()
        self.running = self.tick < self.total_ticks
        if not self.running and self.stage is not None:
            self.windows.close_run()

    def _due(self, t: int) -> bool:
        """Whether windows turn at tick ``t`` of this stage and are not handled yet."""
        return t in self.stage.event_set and self._handled != (self.stage.k, t)

    def _run_block(self, until: int, longest: int) -> None:
        """Step the engine to the next window boundary (or further, when it performs them)."""
        stage, t0 = self.stage, self.tick
        k = bisect.bisect_right(stage.events, t0)  # the next event after the tick
        t1 = min(stage.events[k] if k < len(stage.events) else until, until, t0 + longest)
        crossed = None
        if stage.fused is not None and stage.fused[0] <= t0 < stage.fused[1]:
            # the boundaries up to the next collection (or the stage's end) in one block
            t1 = min(until, stage.fused[1], t0 + longest)
            if self.collect:
                r = bisect.bisect_right(self.schedule.round_ticks, t0)
                if r < len(self.schedule.round_ticks):
                    t1 = min(t1, self.schedule.round_ticks[r])
            crossed = stage.crossings(t0, t1, self.start, self.T)
        uniforms = self.rng.random((t1 - t0, self.n_uniforms))
        if crossed is None:
            block = self.engine.run(t0, t1, uniforms)
        else:
            block = self.engine.run(t0, t1, uniforms, bounds=crossed[0])
        ending = (
            0 if crossed is None else int((crossed[1] <= stage.windows[crossed[0].agent]).sum())
        )
        ended = self.windows.fold(t0, block, stage, self.ctl, self.engine, ending)
        if crossed is not None and ended is not None:
            self.recorder.close_crossed(t0, crossed, block, ended, stage)
            rounds = self.schedule.round_ticks
            while self._n_rounds_done < len(rounds) and t0 < rounds[self._n_rounds_done] < t1:
                self._n_rounds_done += 1  # completed inside the block (nothing collects)
        del block, uniforms, crossed  # before the next block is made (bounded, but large)
        self.tick = t1

    def _enter_stage(self, k: int) -> None:
        """Every arm idle, then the plan of stage ``k``, its buffers and its groups."""
        self.mode[:] = IDLE
        self.attend[:] = -1
        plan = self.schedule.stages[k][2]
        for i, (mode, _, _) in plan.items():
            if mode == SCRIPTED and self.script[i] is None:
                raise RuntimeError(f"agent {self.specs[i].id} has no demonstration to perform")
        in_kernel = (
            self.windows_in_kernel
            and getattr(self.engine, "takes_bounds", False)
            and not self.recorder.embodiments_change
            and not self.attention.biased.any()
            and not self.pop.ideal.any()
        )
        self.stage = Stage(k, self.schedule.stages, self.pop, self.start, self.attention, in_kernel)
        self.windows.open_stage(self.stage.n_rounds)

    def _handle_at(self, t: int) -> None:
        """The window boundaries at tick ``t`` of this stage, then the collection due at ``t``."""
        self.boundaries.turn(t, self.stage, self.engine)
        self._handled = (self.stage.k, t)
        r = self.schedule.round_at.get(t)
        if r is not None and r == self._n_rounds_done:
            self._collect_round(r)

    # --- the DataCollector --------------------------------------------------------------
    def _collect_round(self, r: int) -> None:
        """Set the model reporters for round ``r`` and collect (see :mod:`.collect`)."""
        self._n_rounds_done = r + 1
        if not self.collect:
            return
        self.recorder.write_closed()  # the reporters read the rows so far
        _, stage, e = self.rounds[r]
        self.reported_exposure = e
        self.reported_generation = stage + 1 if self.protocol == "generational" else None
        rec = self.recorder
        values = round_values(
            self.windows.round_err[e],
            self.pop.imitators,
            rec.latest,
            rec.history,
            rec.last_behaviours,
            self.pop.ids,
            self.step_deg,
            self.with_measures,
        )
        self.mean_error, self.majority_share, self.traditions, self.consensus = values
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
