"""The model of one run, built from its specification, run, and its records.

:func:`build_model` turns a :class:`~culture_sim.scenario.runs.RunSpec` into a
:class:`~culture_sim.model.CultureModel` (its agents and graph from
:func:`~culture_sim.scenario.parts.parts_of_run`); :func:`execute_run` builds, runs and returns
its :class:`RunRecords` (what the batch runner writes to CSV). The runs themselves, their
points and seeds, are laid out by :mod:`.runs`.

Examples:
    >>> from culture_sim.scenario import load_scenario
    >>> from culture_sim.scenario.runs import expand_runs
    >>> records = execute_run(expand_runs(load_scenario("embedded:quickstart"))[0])
    >>> records.run["n_agents"]
    3
"""

from __future__ import annotations

import gc
import json
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from ..model.model import EXPOSURE_COLUMNS, CultureModel
from ..model.rows import ColumnRows, FloatColumn
from .collector import paused_collection
from .parts import Parts, parts_of_run, structure_depends_on_seed
from .runs import RunSpec
from .schema import Scenario

__all__ = [
    "RunRecords",
    "build_model",
    "execute_run",
    "run_records",
    "model_arguments",
    "plain_value",
    "plain_column",
    "RUN_FIELDS",
]

#: runs.csv fields that come from a run (after run_id, replicate, seed, swept columns, status,
#: message, wall_s).
RUN_FIELDS = [
    "n_agents",
    "n_edges",
    "converged_tick",
    "traditions",
    "diversity_shannon",
    "diversity_simpson",
    "consensus",
    "majority_share",
    "tradition_survival",
    "stable_tick",
    "consensus_tick",
    "spread_share",
    "t50",
    "spread_radius",
    "acquisition_distance_rho",
    "t50_acquired",
]


@dataclass
class RunRecords:
    """What one run produced, ready for the CSV writers.

    Attributes:
        exposures: One row per agent x exposure, keys ``EXPOSURE_COLUMNS`` in order (a
            :class:`~culture_sim.model.rows.ColumnRows`: dicts read from columns).
        run: The runs.csv fields after the run columns (:data:`RUN_FIELDS`).
        ticks: One row per agent x tick (``agent, exposure, tick, action, state, tip_x,
            tip_y, error``; a :class:`~culture_sim.model.rows.ColumnRows`) when the scenario
            asks for ``output.ticks``, else ``None``.
        tables: The ``diffusion``, ``fidelity_by_distance``, ``transmission``,
            ``acquisitions`` and ``traditions`` rows.
    """

    exposures: Sequence[dict]
    run: dict
    ticks: Sequence[dict] | None
    tables: dict = field(default_factory=dict)


def model_arguments(sc: Scenario, seed: int, *, record_ticks: bool | None = None) -> dict:
    """The :class:`~culture_sim.model.CultureModel` arguments of scenario ``sc`` run with ``seed``.

    Args:
        sc: A scenario without a sweep (one point, see :func:`resolve_point`).
        seed: The run's seed (structure and model).
        record_ticks: Override the scenario's ``output.ticks`` (e.g. to replay a run's traces).
    """
    return _arguments(sc, seed, parts_of_run(sc, seed), record_ticks)


def _arguments(sc: Scenario, seed: int, parts: Parts, record_ticks: bool | None) -> dict:
    """:func:`model_arguments` with the run's agents and graph given."""
    return dict(
        agents=parts.specs,
        graph=parts.graph,
        exposures=sc.exposures,
        protocol=sc.protocol,
        ticks_per_exposure=sc.ticks_per_exposure,
        step=sc.step,
        record_ticks=sc.output.ticks if record_ticks is None else record_ticks,
        engine=sc.engine,
        max_period=sc.max_period,
        rng=seed,
        turnover=parts.turnover,
        acquired_identity=sc.measures.acquired_identity,
        acquired_disparity=sc.measures.acquired_disparity,
        stable_for=sc.measures.stable_for,
    )


def build_model(spec: RunSpec, *, record_ticks: bool | None = None, collect: bool = True):
    """The :class:`~culture_sim.model.CultureModel` of one run.

    Args:
        spec: The run.
        record_ticks: Override the scenario's ``output.ticks`` (e.g. to replay a run's traces).
        collect: Fill the model's DataCollector at each exposure end (see ``CultureModel``).
    """
    sc = Scenario.model_validate(spec.scenario)
    return CultureModel(
        **model_arguments(sc, spec.seed, record_ticks=record_ticks), collect=collect
    )


class _LastPoint:
    """The scenario of the last point run in this process, validated, and its agents and graph.

    The runs of a point follow each other and share its scenario, and their agents and
    graph unless the seed lays them out (a random population, a generated graph): those are
    then built once per point, not once per run (a batch run's model only reads them). A
    population of :data:`KEEP_PARTS_AGENTS` arms or more is built for each run, so that its
    graph is not held while the run goes (the model lets go of its own).
    """

    def __init__(self):
        self.key: str | None = None
        self.scenario: Scenario | None = None
        self.parts: Parts | None = None

    def arguments(self, spec: RunSpec, record_ticks: bool | None) -> dict:
        """:func:`model_arguments` of run ``spec`` (and ``record_ticks``)."""
        sc, parts = self._of(spec)
        return _arguments(sc, spec.seed, parts, record_ticks)

    def _of(self, spec: RunSpec) -> tuple[Scenario, Parts]:
        key = json.dumps(spec.scenario, sort_keys=True)
        if key != self.key:
            self.key = None  # until the new scenario validates
            self.scenario, self.parts = Scenario.model_validate(spec.scenario), None
            self.key = key
        if self.parts is not None:
            return self.scenario, self.parts
        parts = parts_of_run(self.scenario, spec.seed)
        if not structure_depends_on_seed(self.scenario) and len(parts.specs) < KEEP_PARTS_AGENTS:
            self.parts = parts
        return self.scenario, parts


#: Arms from which a point's agents and graph are built for each of its runs (see _LastPoint).
KEEP_PARTS_AGENTS = 10_000
_last_point = _LastPoint()


def plain_value(v):
    """``v`` as a Python value if it is a numpy scalar, else ``v`` itself."""
    if isinstance(v, np.generic):
        return v.item()
    return v


def _plain_rows(rows: list[dict], columns=None) -> list[dict]:
    """``rows`` (keys ``columns``, default the first row's) with numpy scalars as Python values.

    Column by column: a column holding no numpy scalar is taken as it is.
    """
    if not rows:
        return []
    if columns is None:
        columns = tuple(rows[0])
        if any(tuple(r) != columns for r in rows):  # rows of different keys: one by one
            return [{k: plain_value(v) for k, v in r.items()} for r in rows]
    values = [plain_column([r.get(c) for r in rows]) for c in columns]
    return [dict(zip(columns, vals, strict=True)) for vals in zip(*values, strict=True)]


def plain_column(values: list) -> list:
    """``values`` with numpy scalars as Python values (the list itself if it holds none)."""
    if isinstance(values, FloatColumn):  # Python floats and None by construction: not read
        return values
    if any(issubclass(t, np.generic) for t in set(map(type, values))):
        return [plain_value(v) for v in values]
    return values


#: From how many arms :func:`execute_run` collects the finished model at once.
COLLECT_FROM_AGENTS = 10_000


def execute_run(spec: RunSpec, *, record_ticks: bool | None = None) -> RunRecords:
    """Build and run one run; return its records."""
    # the exposures table is the record here: no DataCollector reporters (their cost); the
    # cyclic collector is paused meanwhile (what it would walk at each allocation burst)
    with paused_collection():
        model = CultureModel(**_last_point.arguments(spec, record_ticks), collect=False)
        result = model.run(keep_engine=False, keep_graph=False)
        del model
        # the model and its agents refer to each other: collect a large population now, not
        # at some later collection, so that its arrays and graph are gone while its rows are
        # converted and written; a small run is not worth a full collection (tens of ms in
        # a driver holding many objects, paid by every run of a sweep)
        if (result.summary.get("n_agents") or 0) >= COLLECT_FROM_AGENTS:
            gc.collect()
    return run_records(result)


def run_records(result) -> RunRecords:
    """The records of a finished run (a model's ``run()`` result), as :func:`execute_run`'s."""
    table = result.exposures.columns  # column by column, no dict per row
    exposures = ColumnRows({c: plain_column(table[c]) for c in EXPOSURE_COLUMNS})
    run = {k: plain_value(result.summary.get(k)) for k in RUN_FIELDS}
    ticks = None
    if result.ticks is not None:  # column by column too
        ticks = ColumnRows({c: plain_column(v) for c, v in result.ticks.items()})
    tables = {  # a table the model keeps as columns stays columns (transmission)
        name: ColumnRows({c: plain_column(v) for c, v in rows.columns.items()})
        if isinstance(rows, ColumnRows)
        else _plain_rows(rows)
        for name, rows in result.tables.items()
    }
    return RunRecords(exposures, run, ticks, tables)
