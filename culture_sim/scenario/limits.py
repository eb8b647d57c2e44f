"""Limits checked when a scenario is validated, so that a small file cannot ask for the moon.

Three limits, each with the number in its message and an environment variable to change it:

- runs of a sweep (sweep points x replicates): at most :func:`max_runs`, 10^6 by default
  (``CULTURE_SIM_MAX_RUNS``). The run specifications are built in memory, so a 9-key x
  10-value sweep (10^9 runs) would otherwise exhaust the memory before anything runs; a
  design's points are counted from its parameters (:func:`.design.design_points`) before
  any is drawn;
- memory of one run: the model keeps, per agent, the exposure's actions and perceptions
  (``agents x ticks per exposure x joints`` integers, twice) and with ``output.ticks`` every
  tick's row; :func:`run_bytes` estimates it and it must stay below :func:`max_run_bytes`
  (half the machine's memory by default; ``CULTURE_SIM_MAX_RUN_BYTES``);
- size of a graph file (GraphML or edge list): at most :func:`max_graph_bytes`, 10^8 bytes
  by default (``CULTURE_SIM_MAX_GRAPH_BYTES``), checked before the file is read. Parsing
  GraphML takes several times the file's size in memory.

Examples:
    >>> run_bytes(agents=3, ticks=72, joints=3, exposures=20, record_ticks=False)
    10368
"""

from __future__ import annotations

import os

from .errors import ScenarioError

__all__ = [
    "DEFAULT_MAX_RUNS",
    "DEFAULT_MAX_GRAPH_BYTES",
    "MAX_MAGNITUDE",
    "max_runs",
    "max_run_bytes",
    "max_graph_bytes",
    "run_bytes",
    "check_run_count",
    "check_run_memory",
    "check_graph_file",
    "check_graph_memory",
    "check_graph_edges",
    "GRAPH_LINE_BYTES",
]

#: Default largest number of runs (sweep points x replicates) of one scenario.
DEFAULT_MAX_RUNS = 10**6
#: Default largest graph file, in bytes (an edge list of some 5 million edges).
DEFAULT_MAX_GRAPH_BYTES = 100 * 10**6
#: Largest segment length, attention weight or metric weight: sums and squares of such
#: numbers stay finite (``1e308`` would overflow to ``inf`` and make every error 0 or inf).
MAX_MAGNITUDE = 1e9
#: Bytes the graph of an edge list takes per line (an upper estimate: a line's two directed
#: edges and up to two new nodes, each a few dicts in networkx; measured 500 to 720).
GRAPH_LINE_BYTES = 1_000
#: Bytes per recorded tick row (``output.ticks``), an upper estimate of the formatted row.
_TICK_ROW_BYTES = 120


def _env_int(name: str, default: int) -> int:
    text = os.environ.get(name)
    if not text:
        return default
    try:
        value = int(float(text))
    except ValueError:
        raise ScenarioError(f"${name}", "a whole number", repr(text)) from None
    if value < 1:
        raise ScenarioError(f"${name}", "a number >= 1", repr(text))
    return value


def max_runs() -> int:
    """The largest number of runs a scenario may ask for (``CULTURE_SIM_MAX_RUNS``)."""
    return _env_int("CULTURE_SIM_MAX_RUNS", DEFAULT_MAX_RUNS)


def max_run_bytes() -> int:
    """The most memory one run may need (``CULTURE_SIM_MAX_RUN_BYTES``; half the RAM)."""
    try:
        ram = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (AttributeError, ValueError, OSError):  # not POSIX
        ram = 16 * 2**30
    return _env_int("CULTURE_SIM_MAX_RUN_BYTES", ram // 2)


def max_graph_bytes() -> int:
    """The largest graph file a scenario may read, in bytes (``CULTURE_SIM_MAX_GRAPH_BYTES``)."""
    return _env_int("CULTURE_SIM_MAX_GRAPH_BYTES", DEFAULT_MAX_GRAPH_BYTES)


def check_graph_file(path) -> None:
    """Refuse a graph file larger than :func:`max_graph_bytes`, before anything reads it."""
    size = os.stat(path).st_size
    limit = max_graph_bytes()
    if size > limit:
        raise ScenarioError(
            "graph.path",
            f"a graph file of at most {limit:,} bytes (set CULTURE_SIM_MAX_GRAPH_BYTES to "
            "change the limit)",
            f"{str(path)!r} of {size:,} bytes",
        )


def check_graph_edges(edges: float, field: str, what: str) -> None:
    """Refuse a graph of ``edges`` observation edges that would not fit in memory.

    Each directed edge is counted at half :data:`GRAPH_LINE_BYTES` (an edge list's line
    holds two), against :func:`max_run_bytes`, before the graph is built.
    """
    need, limit = edges * GRAPH_LINE_BYTES / 2, max_run_bytes()
    if need > limit:
        raise ScenarioError(
            field,
            f"a graph that fits in memory: {what} has about {edges:,.0f} observation edges, "
            f"which need about {_gb(need)}, more than the limit of {_gb(limit)} (set "
            "CULTURE_SIM_MAX_RUN_BYTES to change it)",
        )


def check_graph_memory(path, lines: int) -> None:
    """Refuse an edge list whose graph (``lines x GRAPH_LINE_BYTES``) would not fit in memory.

    Counted before the graph is built, against :func:`max_run_bytes`.
    """
    need, limit = lines * GRAPH_LINE_BYTES, max_run_bytes()
    if need > limit:
        raise ScenarioError(
            "graph.path",
            f"a graph that fits in memory: {lines:,} edges need about {_gb(need)}, more than "
            f"the limit of {_gb(limit)} (set CULTURE_SIM_MAX_RUN_BYTES to change it)",
            repr(str(path)),
        )


def run_bytes(*, agents: int, ticks: int, joints: int, exposures: int, record_ticks: bool) -> int:
    """Estimated memory of one run: the per-exposure arrays, plus the tick rows if recorded."""
    per_exposure = 2 * agents * ticks * joints * 8
    rows = agents * ticks * exposures * _TICK_ROW_BYTES if record_ticks else 0
    return per_exposure + rows


def _gb(n: float) -> str:
    """``n`` bytes for a message: GB from 0.1 GB, else MB or bytes (never "0.0 GB")."""
    if n >= 1e8:
        return f"{n / 1e9:,.1f} GB"
    if n >= 1e5:
        return f"{n / 1e6:,.1f} MB"
    return f"{n:,.0f} bytes"


def check_run_count(scenario, points: int) -> None:
    """Refuse a scenario with more runs than :func:`max_runs` (before any is built).

    Args:
        scenario: The scenario (replicates, sweep, design: named in the message).
        points: Its number of points, a design's counted, not drawn
            (:func:`~culture_sim.scenario.runs.count_points`).
    """
    limit = max_runs()
    n = points * scenario.replicates
    if n > limit:
        design = getattr(scenario, "design", None)
        raise ScenarioError(
            "design.samples" if design is not None else "sweep" if scenario.sweep else "replicates",
            f"at most {limit:,} runs (points of the sweep and design x replicates; set "
            "CULTURE_SIM_MAX_RUNS to change the limit)",
            f"{n:,} runs ({points:,} points x {scenario.replicates:,} replicates)",
        )


def check_run_memory(scenario, *, agents: int, ticks: int, joints: int, field: str) -> None:
    """Refuse a run whose estimated memory (:func:`run_bytes`) exceeds :func:`max_run_bytes`.

    Args:
        scenario: The scenario (exposures, output).
        agents: Agents of the run.
        ticks: Ticks of one exposure (a demonstrator's behaviour length, or
            ``ticks_per_exposure``).
        joints: The most joints of an arm.
        field: The field that sets ``ticks`` (named in the message).
    """
    need = run_bytes(
        agents=agents,
        ticks=ticks,
        joints=joints,
        exposures=scenario.exposures,
        record_ticks=bool(scenario.output.ticks),
    )
    limit = max_run_bytes()
    if need > limit:
        ticks_part = " and output.ticks" if scenario.output.ticks else ""
        raise ScenarioError(
            field,
            f"a run that fits in memory: {agents:,} agents x {ticks:,} ticks per exposure x "
            f"{joints} joints{ticks_part} need about {_gb(need)} per run, more than the "
            f"limit of {_gb(limit)} (set CULTURE_SIM_MAX_RUN_BYTES to change it)",
        )
