"""The model the browser page steps: a ScenarioModel that also keeps what the page draws.

:class:`ViewModel` *is* the run the page shows: a
:class:`~culture_sim.scenario.mesa_model.ScenarioModel` (so a
:class:`~culture_sim.model.model.CultureModel`) stepped tick by tick. SolaraViz steps it and
its Reset button builds a new one from keyword arguments. The mean error curve is read from the
model's own DataCollector. After every tick the model also records what only the page needs:

- the tip traces of the last ``keep`` exposures of a *sample* of arms (read from the engine's
  states, posed with :class:`~culture_sim.rabit.arm.Arm`); the whole population is never
  copied per tick, so thousands of arms cost the page only their sample;
- the emergence measures (:func:`culture_sim.measures.diversity.emergence`) and a behaviour
  class for every agent, recomputed as exposures close (at most every ``T // 8`` ticks).

Typical use::

    vm = ViewModel("scenarios/ring.yaml", looseness=0.1)
    for _ in range(72):
        vm.step()
    vm.traces[vm.sample[0]]    # [(key, lengths, points (k, 2)), ...], oldest first
    vm.datacollector.get_model_vars_dataframe()    # one row per exposure, as for any run
"""

from __future__ import annotations

import copy
import os
from collections import deque
from dataclasses import replace

import numpy as np

from .. import measures
from ..alice.settings import AliceSettings
from ..figures.draw import graph_layout
from ..rabit.arm import Arm
from ..scenario.load import load_scenario
from ..scenario.mesa_model import ScenarioModel
from ..scenario.runs import expand_runs
from ..scenario.validate import validate_data

__all__ = [
    "ViewModel",
    "ENV_SCENARIO",
    "ranked_classes",
    "choose_sample",
    "alice_defaults",
    "every_imitator",
    "scenario_runs",
]

#: Environment variable naming the scenario file the served page shows.
ENV_SCENARIO = "CULTURE_SIM_VIEW_SCENARIO"

#: Imitators whose behaviours feed the emergence measures at most (a seeded sample beyond).
EMERGENCE_SAMPLE = 400


def ranked_classes(behaviours, step: int = 10, *, merge_top: int = 60) -> np.ndarray:
    """Behaviour class of each ``(lengths, actions)``, relabelled 0 = the largest class.

    Behaviours are grouped by :func:`culture_sim.measures.periods.cyclic_key` (equal up to a cyclic
    shift), then the ``merge_top`` largest groups are joined across joint counts by
    :func:`culture_sim.measures.classes.behaviour_classes` (the ``traditions`` relation). Smaller
    groups stay on their own: they are drawn grey anyway, and merging every group of a large,
    still-learning population would cost seconds per exposure. With at most ``merge_top``
    groups this is exactly ``behaviour_classes`` up to the order of the labels.
    """
    n = len(behaviours)
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    keys: dict = {}
    group = np.empty(n, dtype=np.int64)
    first: list[int] = []
    for i, (_, acts) in enumerate(behaviours):
        g = keys.setdefault(measures.cyclic_key(acts, step), len(first))
        if g == len(first):
            first.append(i)
        group[i] = g
    sizes = np.bincount(group)
    top = sorted(range(len(first)), key=lambda g: (-sizes[g], g))[:merge_top]
    merged = measures.behaviour_classes([behaviours[first[g]] for g in top], step=step)
    label = np.arange(len(first)) + int(merged.max()) + 1 if len(merged) else np.arange(len(first))
    label[top] = merged
    labels = label[group]
    counts = np.bincount(labels)
    present = np.flatnonzero(counts)
    order = sorted(present.tolist(), key=lambda k: (-counts[k], k))
    rank = np.full(len(counts), -1, dtype=np.int64)
    rank[order] = np.arange(len(order))
    return rank[labels]


def choose_sample(model, size: int) -> list[int]:
    """Indices of the arms the page draws: demonstrators first, then imitators spread out.

    Imitators are taken evenly along the agent order (and so along chains and generations);
    the choice is deterministic.
    """
    n = model.n_agents
    size = max(0, min(int(size), n))
    demos = list(model.demonstrators)[: max(1, size // 3) if size else 0]
    is_demo = set(model.demonstrators)
    rest = [i for i in range(n) if i not in is_demo]
    k = size - len(demos)
    if k >= len(rest):
        picked = rest
    elif k > 0:
        picked = [rest[int(j)] for j in np.linspace(0, len(rest) - 1, k).round()]
    else:
        picked = []
    return sorted(set(demos + picked))


def alice_defaults(model) -> AliceSettings:
    """The settings of a model's first imitator (the sliders' starting values)."""
    for s in model.specs:
        if not s.is_demonstrator:
            return s.alice
    return AliceSettings()


def every_imitator(specs: list, **values) -> list:
    """``specs`` with ``values`` (AliceSettings fields; ``None``: keep) set on every imitator."""
    values = {k: v for k, v in values.items() if v is not None}
    if not values:
        return list(specs)
    return [
        s if s.is_demonstrator else replace(s, alice=AliceSettings.of(s.alice, **values))
        for s in specs
    ]


def scenario_runs(source) -> tuple[str, list]:
    """``(name, runs)`` of a scenario file or mapping: its runs as ``culture-sim run`` has them."""
    if isinstance(source, dict):
        sc = validate_data(copy.deepcopy(source))
    else:  # the whole check builds every run: the page builds (and checks) its own
        sc = load_scenario(str(source), check=False)
    return sc.name, list(expand_runs(sc))


_LAYOUTS: dict = {}


def _layout_once(graph, generations: dict) -> dict:
    """The graph's layout, computed once per graph shape (Reset keeps the picture still)."""
    key = (tuple(graph.nodes), hash(tuple(graph.edges)))
    if key not in _LAYOUTS:
        if len(_LAYOUTS) >= 8:
            _LAYOUTS.pop(next(iter(_LAYOUTS)))
        _LAYOUTS[key] = graph_layout(graph, generations)
    return _LAYOUTS[key]


class ViewModel(ScenarioModel):
    """One run of a scenario, stepped tick by tick, with what the page draws.

    The run is exactly run ``run`` of ``culture-sim run`` (same seed), except for the slider
    values, which are set on every imitator (an agent's own ``alice`` values included);
    every other setting of the scenario stays. Parameters are keywords only, as SolaraViz
    rebuilds the model with them on Reset.

    Args:
        source: Path of a scenario file, or its content as a mapping (tests, notebooks).
            Default: the file named by ``$CULTURE_SIM_VIEW_SCENARIO``.
        run: Which run of the scenario's sweep points and replicates (0-based, the run ids
            of ``culture-sim run``).
        looseness: Looseness of every imitator (``None``: as in the scenario).
        proposals: Proposals per tick of every imitator (``None``: as in the scenario).
        synchronize: Synchronisation of every imitator (``None``: as in the scenario).
        sample: How many arms the page draws.
        keep: Exposures of each drawn arm's trace kept (current one included).
        rng: A seed instead of the run's (``None``: the run's, so the page is repeatable).
    """

    def __init__(
        self,
        source: str | dict | None = None,
        *,
        run: int = 0,
        looseness: float | None = None,
        proposals: int | None = None,
        synchronize: bool | None = None,
        sample: int = 9,
        keep: int = 4,
        rng=None,
    ):
        # the scenario is not a parameter named "scenario": Mesa 3.5's Reset would pass its
        # own Scenario object under that name
        source = source if source is not None else os.environ.get(ENV_SCENARIO)
        if source is None:
            raise ValueError(f"ViewModel needs a scenario file (or ${ENV_SCENARIO})")
        name, runs = scenario_runs(source)
        if not 0 <= int(run) < len(runs):
            raise ValueError(f"run must be in 0..{len(runs) - 1} for {name}, got {run}")
        spec = runs[int(run)]
        self.source = source
        self.scenario_name = name
        self.run_id = spec.run_id
        self.n_runs = len(runs)
        self._sliders = dict(looseness=looseness, proposals=proposals, synchronize=synchronize)
        super().__init__(
            source if isinstance(source, dict) else str(source),
            spec.replicate,
            point=spec.point_id,
            rng=rng,
            step_by="tick",
        )
        self.keep = max(1, int(keep))
        self.sample = choose_sample(self, sample)
        self.traces: dict[int, deque] = {i: deque(maxlen=self.keep) for i in self.sample}
        self._arms = {i: self._arm_of(i) for i in self.sample}
        self.emergence: list[tuple[float, dict]] = []
        self.classes = np.full(self.n_agents, -1, dtype=np.int64)
        self.emergence_sample = EMERGENCE_SAMPLE
        self.measurements = 0  # how often classes and emergence were computed
        self._rows_seen = 0
        self._last_measured = -(10**9)
        self._pending = False
        self.layout = _layout_once(
            self.graph, {s.id: self.generation[k] for k, s in enumerate(self.specs)}
        )
        self._record_tips()

    def adjust_arguments(self, arguments: dict) -> dict:
        """The sliders on every imitator; no per-tick table (the page keeps its own)."""
        agents = every_imitator(arguments["agents"], **self._sliders)
        return {**arguments, "agents": agents, "record_ticks": False}

    # --- reading the model ------------------------------------------------------------
    @property
    def rows_seen(self) -> int:
        """Rows of the model's ``exposures`` table read so far."""
        return self._rows_seen

    @property
    def collected(self) -> int:
        """Exposures of the whole population the DataCollector has collected so far."""
        return len(self.datacollector.model_vars.get("mean_error", ()))

    def _arm_of(self, i: int) -> Arm:
        return Arm(self.lengths[i, : self.n_joints[i]].copy(), self.step_deg)

    def exposure_of(self, i: int, t: int) -> tuple[int, int] | None:
        """``(window start, exposure)`` of arm ``i`` at tick ``t``, ``None`` before it acts."""
        start = int(self.start[i])
        if t < start or self.mode[i] == 0:  # IDLE
            return None
        e = (t - start) // self.T
        # past its last window an arm idles on to the end of the stage: not an exposure
        last = self.exposures if self.protocol == "generational" else self.exposures - 1
        return None if e > last else (start, e)

    def pose(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        """``(lengths, state)`` of arm ``i`` now."""
        return self.lengths[i, : self.n_joints[i]].copy(), self.engine.state_of(i)

    def _record_tips(self) -> None:
        t = self.tick - 1  # the tick just run (-1: before the first)
        for i in self.sample:
            lengths, state = self.pose(i)
            arm = self._arms[i]
            if not np.array_equal(arm.lengths, lengths):
                arm = self._arms[i] = Arm(lengths, self.step_deg)
            tip = arm.tip(state)
            key = self.exposure_of(i, t) if t >= 0 else None
            buf = self.traces[i]
            if key is None:
                if not buf:  # at rest before its first window
                    buf.append((None, lengths, [tip]))
                elif buf[-1][0] is None:
                    buf[-1] = (None, lengths, [tip])
                continue
            if not buf or buf[-1][0] != key:
                e, spec = key[1], self.specs[i]
                reset = (
                    spec.is_demonstrator or spec.alice.synchronize or e == 0 or e >= self.exposures
                )
                first = arm.tip(np.zeros(len(lengths))) if reset or not buf else buf[-1][2][-1]
                if buf and buf[-1][0] is None:
                    buf.pop()
                buf.append((key, lengths, [first]))
            buf[-1][2].append(tip)

    def _new_rows(self) -> bool:
        """Whether exposures closed since the last call (new rows in ``exposures``)."""
        n = len(self.datacollector.tables["exposures"]["agent"])
        new, self._rows_seen = n != self._rows_seen, n
        return new

    def _measure(self) -> None:
        last = self.last_behaviours
        ids = [s.id for s in self.specs]
        have = [k for k, a in enumerate(ids) if a in last]
        if have:
            labels = ranked_classes([last[ids[k]] for k in have], self.step_deg)
            self.classes[:] = -1
            self.classes[have] = labels
        imitators = [last[s.id] for s in self.specs if not s.is_demonstrator and s.id in last]
        if len(imitators) > self.emergence_sample:
            pick = np.random.default_rng(0).choice(
                len(imitators), self.emergence_sample, replace=False
            )
            imitators = [imitators[k] for k in sorted(pick)]
        if imitators:
            self.emergence.append((self.tick / self.T, measures.emergence(imitators)))
        self._last_measured = self.tick
        self._pending = False
        self.measurements += 1

    # --- stepping ---------------------------------------------------------------------
    def step(self) -> None:
        """Advance the run by one tick and record what the page shows (past the end: nothing)."""
        if self.tick >= self.total_ticks:
            return
        super().step()
        self._record_tips()
        self._pending |= self._new_rows()
        done = self.tick >= self.total_ticks
        # big populations: classes and emergence cost more, and change slower on the screen
        every = max(1, self.T // 8 if self.n_agents <= 1000 else self.T // 2)
        if self._pending and (done or self.tick - self._last_measured >= every):
            self._measure()

    def mean_error_curve(self) -> dict:
        """``{generation or None: (exposures, mean errors)}`` of the imitators so far.

        Read from the DataCollector's model reporters (one row per exposure of the whole
        population, per generation in the generational protocol).
        """
        mv = self.datacollector.model_vars
        curves: dict = {}
        for g, e, err in zip(mv["generation"], mv["exposure"], mv["mean_error"], strict=True):
            if err is not None:
                curves.setdefault(g, ([], []))
                curves[g][0].append(int(e))
                curves[g][1].append(float(err))
        return {
            g: (np.array(xs), np.array(ys))
            for g, (xs, ys) in sorted(curves.items(), key=lambda kv: (kv[0] is None, kv[0]))
        }
