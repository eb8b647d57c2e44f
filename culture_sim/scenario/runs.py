"""The runs of a scenario: its points, their seeds, and a run specification per replicate.

:func:`expand_runs` lays out the runs of a scenario (the full sweep grid in the scenario's
order, each grid point crossed with the design's points, then the replicates of each point)
as small picklable :class:`RunSpec` s; :func:`resolve_point` is the scenario at one point.

Seeds: run ``(point, replicate)`` gets the first 63 bits of
``SeedSequence(seed, spawn_key=(*key(point), replicate))``, ``key(point)`` being four 32-bit
words of the sha256 of the point's ``path -> value`` pairs (sorted by path, :func:`point_key`).
Adding a replicate or a sweep value (or reordering the sweep) never changes an existing run's
seed. The values drawn by a ``design:`` (:mod:`.design`) are left out of ``key(point)``: every
design point of a grid point sees the same seeds (common random numbers), so adding samples
never changes a seed either. The run's seed seeds the model; the random embodiment layout of
a population uses ``[seed, 1]``, a random graph generator ``[seed, 2]`` (truncated to 32 bits
for networkx), the initial behaviours of a population ``[seed, 3]``.

Examples:
    >>> from culture_sim.scenario import load_scenario
    >>> runs = expand_runs(load_scenario("embedded:quickstart"))
    >>> runs[0].run_id, runs[0].replicate, runs[0].point
    (0, 0, {})
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .design import design_of, design_points
from .errors import ScenarioError, format_path
from .limits import check_run_count
from .paths import FROZEN_PATHS, check_path, parse_path, set_path
from .schema import Scenario
from .validate import validate_data

__all__ = [
    "RunSpec",
    "expand_runs",
    "derive_seed",
    "point_key",
    "run_seed",
    "find_point",
    "scenario_points",
    "count_points",
    "resolve_point",
]


@dataclass(frozen=True)
class RunSpec:
    """One run of a scenario (small and picklable).

    Attributes:
        run_id: Position in the grid (sweep points in grid order, then replicates).
        replicate: Replicate number within the point (0-based).
        seed: The run's seed (see the module docstring).
        point: Swept dotted path -> value: the sweep's paths in order, then the design's.
        scenario: The resolved scenario content (plain data) for this point.
        point_id: The point's number (grid points in order, each crossed with the design's
            points in order).
    """

    run_id: int
    replicate: int
    seed: int
    point: dict
    scenario: dict
    point_id: int = 0


def point_key(point: dict) -> tuple[int, ...]:
    """The four 32-bit words of the sha256 of ``point``'s pairs that key its seeds."""
    text = json.dumps(sorted(point.items()), sort_keys=True, separators=(",", ":"))
    digest = hashlib.sha256(text.encode()).digest()
    return tuple(int.from_bytes(digest[4 * k : 4 * k + 4], "little") for k in range(4))


def derive_seed(master: int, point: dict, replicate: int) -> int:
    """The seed of replicate ``replicate`` of sweep point ``point``.

    Examples:
        >>> derive_seed(7, {}, 0) == derive_seed(7, {}, 0) != derive_seed(7, {}, 1)
        True
    """
    ss = np.random.SeedSequence(int(master), spawn_key=(*point_key(point), int(replicate)))
    return int(ss.generate_state(1, dtype=np.uint64)[0] >> np.uint64(1))


def scenario_points(scenario: Scenario) -> list[dict]:
    """Every point (``path -> value``): the sweep's full grid, each crossed with the design's.

    In the order of ``points.csv`` (the index is the ``point_id``).
    """
    paths = list(scenario.sweep)
    grid = [
        dict(zip(paths, values, strict=True))
        for values in itertools.product(*(scenario.sweep[p] for p in paths))
    ]
    if scenario.design is None:
        return grid
    drawn = design_of(scenario).points
    return [{**g, **d} for g in grid for d in drawn]


def count_points(scenario: Scenario) -> int:
    """How many points :func:`scenario_points` gives: grid points x design points.

    A design's points are counted from its parameters, not drawn
    (:func:`~culture_sim.scenario.design.design_points`), so that the run-count limit
    refuses a design of 10^9 points before they would fill the memory.

    Raises:
        ScenarioError: A design parameter that does not exist, is swept too, is fixed per
            run, or has a range the field refuses.
    """
    n = 1
    for values in scenario.sweep.values():
        n *= len(values)
    if scenario.design is not None:
        n *= design_points(scenario)
    return n


def run_seed(scenario: Scenario, point: dict, replicate: int) -> int:
    """The seed of replicate ``replicate`` at ``point`` (``path -> value``) of ``scenario``.

    Only the values of swept paths count (a design's drawn values do not, see the module's
    doc), so a value that is not on the sweep's grid gets the seed the command line gives it
    once the value is added to the sweep.
    """
    swept = {k: v for k, v in point.items() if k in scenario.sweep}
    return derive_seed(scenario.seed, swept, replicate)


def find_point(scenario: Scenario, values: dict, index: int = 0) -> tuple[dict, int | None]:
    """The point of ``scenario`` that has ``values`` (``path -> value``), and its point id.

    The candidates are the scenario's points (:func:`scenario_points`) whose values equal
    ``values``; when none does (a value off the sweep's grid or the design), they are the
    scenario's points with ``values`` put in place of their own (repeats left out), and have
    no point id. ``index`` picks one of the candidates, in order.

    Raises:
        ScenarioError: ``index`` is not the index of a candidate.

    Examples:
        >>> from culture_sim.scenario import load_scenario
        >>> sweep = load_scenario("scenarios/sweep.yaml")
        >>> find_point(sweep, {"alice.looseness": 0.1}), find_point(sweep, {}, 1)
        (({'alice.looseness': 0.1}, 1), ({'alice.looseness': 0.1}, 1))
        >>> find_point(sweep, {"alice.looseness": 0.05})
        ({'alice.looseness': 0.05}, None)
    """
    points = scenario_points(scenario)
    ids = [k for k, p in enumerate(points) if all(p.get(q) == v for q, v in values.items())]
    candidates = [(points[k], k) for k in ids]
    if not candidates:
        for p in points:
            moved = {**p, **values}
            if moved not in [c for c, _ in candidates]:
                candidates.append((moved, None))
    if not 0 <= int(index) < len(candidates):
        where = "points with these values" if values else "points"
        raise ScenarioError(
            "point",
            f"an integer in 0..{len(candidates) - 1} (the scenario has {len(candidates)} {where})",
            repr(index),
        )
    point, point_id = candidates[int(index)]
    return dict(point), point_id


def resolve_point(scenario: Scenario, point: dict) -> Scenario:
    """The scenario with one sweep point's values set, validated (sweep emptied).

    Raises:
        ScenarioError: A sweep path that does not exist or a value the schema refuses, named
            ``sweep["path"][k]``.
    """
    # the validated content (not the file's raw mapping), so that a model_copy(update=...)
    # of a loaded scenario is honoured
    raw = scenario.model_dump(mode="json")
    raw.pop("sweep", None)
    raw.pop("design", None)
    for path, value in point.items():
        if path in scenario.sweep and value in scenario.sweep[path]:
            field = ("sweep", path)
            where = format_path((*field, scenario.sweep[path].index(value)))
        elif path in scenario.sweep:  # a value off the grid (ScenarioModel)
            field = ("sweep", path)
            where = f"{format_path(field)} (the value {value!r})"
        else:  # drawn by the design
            field = ("design", "parameters", path)
            where = f"{format_path(field)} (the value {value!r})"
        try:
            parts = parse_path(path)
        except ValueError as e:
            raise ScenarioError(format_path(field), str(e)) from None
        problem = check_path(parts, FROZEN_PATHS)
        if problem:
            raise ScenarioError(format_path(field), problem)
        try:
            set_path(raw, parts, copy.deepcopy(value))
        except ScenarioError as e:
            raise ScenarioError(format_path(field), e.expected, e.got) from None
        try:
            validate_data(raw)
        except ScenarioError as e:
            raise ScenarioError(
                where, f"{e.expected} (at {e.path or 'the top level'})", e.got
            ) from None
    sc = validate_data(raw)
    base = Path(scenario.source).parent if scenario.source else Path.cwd()
    if sc.graph.kind == "file" and not Path(sc.graph.path).is_absolute():
        sc = sc.model_copy(
            update={
                "graph": sc.graph.model_copy(update={"path": str((base / sc.graph.path).resolve())})
            }
        )
    sc.set_origin(scenario.source, scenario.sha256)
    return sc


def expand_runs(scenario: Scenario) -> list[RunSpec]:
    """Every run of ``scenario``: sweep points in grid order, then replicates.

    ``run_id = point_index * replicates + replicate``.
    """
    check_run_count(scenario, count_points(scenario))  # before building a list of every run
    key = json.dumps(scenario.model_dump(mode="json"), sort_keys=True)
    cached = scenario.derived("runs", key)
    if cached is not None:
        return list(cached)
    runs = []
    for p_idx, point in enumerate(scenario_points(scenario)):
        content = resolve_point(scenario, point).model_dump(mode="json")
        for r in range(scenario.replicates):
            runs.append(
                RunSpec(
                    run_id=p_idx * scenario.replicates + r,
                    replicate=r,
                    seed=run_seed(scenario, point, r),
                    point=dict(point),
                    scenario=content,
                    point_id=p_idx,
                )
            )
    scenario.keep_derived("runs", key, tuple(runs))
    return list(runs)
