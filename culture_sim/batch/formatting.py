"""One run's records as CSV text, formatted where the run executed (:func:`format_run`).

Each run's rows are sorted by agent (:func:`~.cells.natural_key`) then exposure (then tick)
and arrive at the driver as one text *block* per table (:class:`RunOutput`), which the
results folder appends as it is (:class:`~.folder.ResultsFolder`). Large blocks are
:class:`Lines`, made a chunk at a time as they are written, never held as one text.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass

from .cells import cell, csv_line, csv_lines, natural_key
from .layout import DIFFUSION_TABLES, SUMMARY_COLUMNS, TICK_COLUMNS, TableLayout

__all__ = ["LINES_CHUNK", "Lines", "RunOutput", "chunks_of", "failed_run", "format_run"]


class Lines:
    """CSV lines made chunk by chunk each time they are read, never held as one text.

    A large run's rows would take about as much memory as text as they do as records; the
    folder writes the chunks as they are made (:meth:`.folder.ResultsFolder.write`). Sent to another
    process (pickled), the lines are made once and travel as their chunks.

    Args:
        make: Returns an iterator over the chunks (``str``), the same ones at every call.
    """

    def __init__(self, make: Callable[[], Iterable[str]]):
        self._make = make

    def __iter__(self) -> Iterator[str]:
        return iter(self._make())

    def __str__(self) -> str:
        return "".join(self)

    def __eq__(self, other) -> bool:
        if isinstance(other, str | Lines):
            return str(self) == str(other)
        return NotImplemented

    __hash__ = None  # type: ignore[assignment] - compared by text

    def __repr__(self) -> str:
        return f"Lines({str(self)!r})"

    def __reduce__(self):
        return (_made_lines, (list(self),))


def _made_lines(chunks: list[str]) -> Lines:
    """:class:`Lines` over chunks already made (how they arrive from a worker)."""
    return Lines(lambda: chunks)


def chunks_of(text: str | Lines) -> Iterable[str]:
    """The pieces of a table's text: itself, or the chunks of :class:`Lines`."""
    return (text,) if isinstance(text, str) else text


@dataclass(frozen=True)
class RunOutput:
    """What the driver receives for one run: its rows as CSV text, ready to append.

    Attributes:
        run_id: The run.
        ok: Whether the run completed (``status`` ``ok``).
        message: The error message of a failed run (else empty).
        exposures: Lines of ``exposures.csv`` (sorted by agent, exposure; :class:`Lines`
            made from the run's records as they are written, or text).
        runs: The run's line of ``runs.csv``.
        ticks: Lines of ``ticks.csv`` (empty without ``output.ticks``; as ``exposures``).
        diffusion: Lines of ``diffusion.csv``.
        fidelity_by_distance: Lines of ``fidelity_by_distance.csv``.
        transmission: Lines of ``transmission.csv``.
        acquisitions: Lines of ``acquisitions.csv``.
        traditions: Lines of ``traditions.csv``.
    """

    run_id: int
    ok: bool
    message: str
    exposures: str | Lines
    runs: str
    ticks: str | Lines = ""
    diffusion: str = ""
    fidelity_by_distance: str = ""
    transmission: str = ""
    acquisitions: str = ""
    traditions: str = ""


def _prefix(spec, layout: TableLayout) -> list:
    point_id = getattr(spec, "point_id", None)
    return [spec.run_id, spec.replicate, spec.seed, point_id, *layout.values(spec.point or {})]


#: Rows formatted at once by :func:`_sorted_lines` (bounds the memory of their fields).
LINES_CHUNK = 65536


def _sorted_lines(prefix: list, rows, columns: Sequence[str], by: Sequence[str]) -> Lines:
    """The CSV lines of one run's ``rows``, sorted by agent, then by the columns ``by``.

    ``rows``: dicts, a :class:`~culture_sim.model.rows.ColumnRows` whose columns are read
    as they are (no dict per row), or a mapping of columns. Agents sort by
    :func:`natural_key`; the sort is stable. The same text as one :func:`csv_line` per sorted
    row, made :data:`LINES_CHUNK` rows at a time as they are read (:class:`Lines`), so that
    neither the fields of all rows nor their whole text ever exist at once.
    """
    return Lines(lambda: _sorted_chunks(prefix, rows, columns, by))


def _sorted_chunks(prefix: list, rows, columns: Sequence[str], by: Sequence[str]):
    """The chunks of :func:`_sorted_lines` (a generator)."""
    table = rows if isinstance(rows, Mapping) else getattr(rows, "columns", None)
    if table is None:
        rows = list(rows)
        agents = [r["agent"] for r in rows]

        def column(c):
            return [r.get(c) for r in rows]
    else:
        agents = table["agent"]
        n = len(agents)

        def column(c):
            return table[c] if c in table else [None] * n

    keys = {a: natural_key(a) for a in set(agents)}
    rank, last, r = {}, None, -1
    for a in sorted(keys, key=keys.__getitem__):  # equal keys: equal ranks (a stable sort)
        if r < 0 or keys[a] != last:
            r, last = r + 1, keys[a]
        rank[a] = r
    ranks = list(map(rank.__getitem__, agents))
    sort_keys = list(zip(ranks, *map(column, by), strict=True))
    order = sorted(range(len(agents)), key=sort_keys.__getitem__)
    del sort_keys, ranks

    def taker(values):  # a FloatColumn takes its rows itself
        take = getattr(values, "take", None)
        return take if take is not None else lambda rows: list(map(values.__getitem__, rows))

    cols = [taker(column(c)) for c in columns]
    for lo in range(0, len(order), LINES_CHUNK):
        yield csv_lines(prefix, [take(order[lo : lo + LINES_CHUNK]) for take in cols])


def _table_lines(prefix: list, rows, columns: Sequence[str]) -> str | Lines:
    """The CSV lines of ``rows`` in their order.

    ``rows``: dicts, or a :class:`~culture_sim.model.rows.ColumnRows` whose columns are read
    as they are, :data:`LINES_CHUNK` rows at a time, as :class:`Lines`.
    """
    table = getattr(rows, "columns", None)
    if table is None:
        rows = list(rows)
        return csv_lines(prefix, [[r.get(c) for r in rows] for c in columns])
    n = len(rows)

    def chunks():
        for lo in range(0, n, LINES_CHUNK):
            hi = min(n, lo + LINES_CHUNK)
            yield csv_lines(
                prefix, [table[c][lo:hi] if c in table else [None] * (hi - lo) for c in columns]
            )

    return Lines(chunks)


def format_run(spec, records, layout: TableLayout, wall_s: float) -> RunOutput:
    """Format one finished run's records (a ``RunRecords``) as CSV blocks."""
    prefix = _prefix(spec, layout)
    exposures = _sorted_lines(prefix, records.exposures, layout.exposure_columns, ("exposure",))
    ticks = ""
    if layout.ticks and records.ticks is not None:
        by = ("exposure", "tick")
        ticks = _sorted_lines(prefix, records.ticks, TICK_COLUMNS, by)
    summary = records.run or {}
    runs = csv_line(
        [*prefix, "ok", "", f"{wall_s:.3f}", *(summary.get(c) for c in SUMMARY_COLUMNS)]
    )
    extra = getattr(records, "tables", None) or {}
    diffusion = {
        t: _table_lines(prefix, extra.get(t, ()), cols) for t, cols in DIFFUSION_TABLES.items()
    }
    return RunOutput(spec.run_id, True, "", exposures, runs, ticks, **diffusion)


def failed_run(spec, layout: TableLayout, message: str, wall_s: float | None) -> RunOutput:
    """The ``runs.csv`` line of a run that failed (no rows in the other tables)."""
    message = cell(message)
    wall = "" if wall_s is None else f"{wall_s:.3f}"
    runs = csv_line(
        [*_prefix(spec, layout), "failed", message, wall, *([None] * len(SUMMARY_COLUMNS))]
    )
    return RunOutput(spec.run_id, False, message, "", runs, "")
