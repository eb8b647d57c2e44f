"""The results folder: tidy CSV tables streamed run by run, resumable, and the manifest.

A results folder holds (docs/results.md):

``exposures.csv``
    one row per run x agent x exposure: ``run_id, replicate, seed, point_id,`` the swept paths
    whose values are scalars, then the model's :data:`culture_sim.model.model.EXPOSURE_COLUMNS`;
``runs.csv``
    one row per run: ``run_id, replicate, seed, point_id,`` the scalar swept paths,
    ``status, message, wall_s`` and the run's summary measures (:data:`RUN_COLUMNS`);
``points.csv``
    one row per sweep or design point: ``point_id, label`` and every swept path, lists and
    mappings as JSON (:func:`write_points`); the tables above refer to it by ``point_id``;
the diffusion tables
    ``diffusion.csv``, ``fidelity_by_distance.csv``, ``transmission.csv``,
    ``acquisitions.csv`` and ``traditions.csv`` (:data:`DIFFUSION_TABLES`: the run columns,
    then the measures' columns; ``docs/measures.md``);
``ticks.csv``
    (with ``output.ticks``) ``run_id`` and :data:`TICK_COLUMNS`;
``manifest.json``
    versions, the scenario (file hash and resolved content), executor, times.

How the files are written, and why:

- Each run's rows are formatted where the run executed (:func:`format_run`), sorted by agent
  then exposure (then tick), and arrive at the driver as one text *block* per table. The
  driver appends the blocks of ``exposures.csv`` and ``ticks.csv`` first and the run's line of
  ``runs.csv`` last, flushing after each run: a line in ``runs.csv`` is the commit mark of its
  run. An interrupted sweep therefore leaves at most one unfinished block at the end of each
  file (plus a half-written line), which :meth:`ResultsFolder.open` cuts off on resume.
- While a sweep runs, blocks are in completion order. :meth:`ResultsFolder.finalize` rewrites
  each table with its blocks in ``run_id`` order into a temporary file and renames it over the
  original (atomic on POSIX); it holds an index of blocks, never the rows, in memory.
- Cells are formatted by :func:`cell`: floats with ``repr`` (the shortest text that reads back
  to the same double), so the bytes depend on the values only, not on the executor.

Agents are sorted by their id in *natural* order (digit runs compare as numbers, so
``imitator2`` comes before ``imitator10`` and numeric ids sort numerically), then by exposure.
"""

from __future__ import annotations

import contextlib
import csv
import datetime as _dt
import functools
import hashlib
import io
import json
import math
import os
import platform
import re
import sys
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path

from ..scenario.build import RUN_FIELDS
from ..version import __version__
from .read import points_cells, read_typed, swept_types
from .safe_io import open_existing, write_atomic

__all__ = [
    "BatchError",
    "ResultsFolderError",
    "Lines",
    "RunOutput",
    "TableLayout",
    "ResultsFolder",
    "RUN_COLUMNS",
    "SUMMARY_COLUMNS",
    "TICK_COLUMNS",
    "cell",
    "format_run",
    "failed_run",
    "natural_key",
    "check_empty",
    "resolve_results_folder",
    "shorten",
    "FolderLock",
    "ResultsWriteError",
    "content_sha256",
    "write_manifest",
    "read_manifest",
    "manifest_parts",
    "version_changes",
    "versions",
    "incomplete",
    "write_points",
    "read_table",
    "write_parquet",
]

#: Columns every table starts with (before the swept paths).
ID_COLUMNS = ["run_id", "replicate", "seed", "point_id"]
#: Run-level measures from the model (``RunRecords.run``): the scenario layer's list.
SUMMARY_COLUMNS = list(RUN_FIELDS)
#: ``runs.csv`` columns after the swept paths.
RUN_COLUMNS = ["status", "message", "wall_s", *SUMMARY_COLUMNS]
#: ``ticks.csv`` columns after ``run_id``.
TICK_COLUMNS = ["agent", "exposure", "tick", "action", "state", "tip_x", "tip_y", "error"]

#: The diffusion tables (run columns, then :mod:`culture_sim.measures.diffusion`'s columns).
DIFFUSION_TABLES = {
    "diffusion": ("exposure", "tradition", "adopters", "reachable", "share"),
    "fidelity_by_distance": (
        "distance",
        "group",
        "count",
        "action_identity_to_origin",
        "shape_disparity_to_origin",
        "action_edit_distance_to_origin",
        "phase_identity_to_origin",
        "acquired_share",
    ),
    "transmission": ("agent", "exposure", "model", "tradition", "model_tradition", "same_class"),
    "acquisitions": (
        "agent",
        "first_exposure",
        "source",
        "source_distance",
        "path_length",
        "distance",
        "tradition",
    ),
    "traditions": ("tradition", "seeded", "first_exposure", "peak_share", "final_share"),
}
TABLES = ("exposures", "runs", "ticks", *DIFFUSION_TABLES)
_TMP_SUFFIX = ".tmp"
#: The lock file of a results folder (held while a sweep writes it; see :class:`FolderLock`).
LOCK_NAME = ".culture-sim.lock"
_EMPTY_SHA = hashlib.sha256(b"").hexdigest()
#: The journal of a results folder: one JSON line per committed run (see :class:`ResultsFolder`).
JOURNAL_NAME = ".culture-sim.journal"


class BatchError(Exception):
    """A sweep that cannot start or go on (bad results folder, scheduler unreachable...)."""


class ResultsFolderError(BatchError):
    """The results folder cannot be used: not empty without ``resume``, or from another sweep.

    The command line reports it as an invalid command (exit code 2), with nothing written.
    """


class ResultsWriteError(BatchError):
    """The results folder could not be written (disk full, permissions...): names the path.

    The command line exits with code 3; what was written stays resumable.
    """


class SchedulerLost(BatchError):
    """The Dask scheduler went away in the middle of a sweep: names it and how to resume.

    The runs that had finished are kept (the manifest says ``interrupted``); the runs that
    were in flight are lost with the scheduler and run again by ``--resume``. The command
    line exits with code 4.
    """


# --- cells and rows -------------------------------------------------------------------------
def cell(value) -> str:
    r"""The CSV text of one value, the same bytes on every machine and executor.

    ``None`` is empty; floats use ``repr`` (shortest round-trip text, ``nan``, ``inf``);
    integers and numpy scalars print as Python numbers; sequences join with ``|`` (as in
    ``20|20|20``); mappings become sorted JSON; line breaks in text become spaces, so that one
    record is always one line.

    Examples:
        >>> [cell(v) for v in (None, 0.1, 2, True, (20, 20.5), "a\nb")]
        ['', '0.1', '2', 'True', '20|20.5', 'a b']
    """
    if value is None:
        return ""
    if isinstance(value, str):
        return value.replace("\r\n", " ").replace("\n", " ").replace("\r", " ")
    if isinstance(value, bool):
        return str(value)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):  # also numpy.float64, whose own repr is "np.float64(...)"
        return float.__repr__(float(value))
    if isinstance(value, Mapping):
        return cell(json.dumps(value, sort_keys=True, default=str))
    if isinstance(value, (list, tuple)):
        return "|".join(cell(v) for v in value)
    # numpy scalars and arrays, without importing numpy here
    if hasattr(value, "dtype") and hasattr(value, "tolist"):
        return cell(value.tolist())
    return cell(str(value))


def _line(values: Iterable) -> str:
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerow([cell(v) for v in values])
    return buf.getvalue()


def _quoted(text: str) -> str:
    """``text`` as the csv module writes one field (minimal quoting)."""
    if "," in text or '"' in text or "\n" in text or "\r" in text:
        return '"' + text.replace('"', '""') + '"'
    return text


#: :func:`cell` of values of these exact types, without its chain of checks
_CELL_OF_TYPE = {
    type(None): lambda v: "",
    int: int.__repr__,
    bool: str,
    float: float.__repr__,
}


def _float_fields(values: list) -> list[str]:
    """:func:`cell` of floats and ``None``, each distinct value made text once.

    ``repr`` of a float costs about ten times a dict lookup, and a run's columns repeat
    their values (tips of the same poses, errors of the same actions).
    """
    text = dict.fromkeys(values)
    for v in text:
        text[v] = "" if v is None else float.__repr__(v)
    fields = list(map(text.__getitem__, values))
    if 0.0 in text:  # 0.0 and -0.0 are one key, but their texts differ
        fields = [float.__repr__(v) if v == 0 else f for v, f in zip(values, fields, strict=True)]
    return fields


def _column(values: list) -> list[str]:
    """The CSV fields of one column: :func:`cell` of each value, quoted as ``_line`` does."""
    kinds = set(map(type, values))
    if float in kinds and kinds <= {float, type(None)}:  # (1 == 1.0 == True: not with those)
        return _float_fields(values)
    if kinds <= _CELL_OF_TYPE.keys():  # numbers and None: nothing to quote
        if len(kinds) == 1:
            return list(map(_CELL_OF_TYPE[kinds.pop()], values))
        return [_CELL_OF_TYPE[type(v)](v) for v in values]
    if kinds == {str}:  # text: cell() only replaces line breaks, and there are rarely any
        joined = "\x00".join(values)
        texts = values if "\n" not in joined and "\r" not in joined else [cell(v) for v in values]
    else:
        texts = [cell(v) for v in values]
    joined = "\x00".join(texts)
    if "," in joined or '"' in joined or "\n" in joined or "\r" in joined:
        return [_quoted(t) for t in texts]
    return texts


def _lines(prefix: list, columns: list[list]) -> str:
    """CSV lines of ``prefix`` (the same in every line) followed by ``columns`` of values.

    The same text as one :func:`_line` per row, built a column at a time.
    """
    if not columns or not columns[0]:
        return ""
    if not prefix and len(columns) == 1:  # a lone empty field is written as ""
        return "".join(_line([v]) for v in columns[0])
    head = "".join(_quoted(cell(v)) + "," for v in prefix)
    fields = [_column(values) for values in columns]
    return "".join(head + ",".join(row) + "\n" for row in zip(*fields, strict=True))


_DIGITS = re.compile(r"(\d+)")


def natural_key(text) -> tuple:
    """Sort key comparing digit runs as numbers: ``a2 < a10``; ties broken by the raw text."""
    s = str(text)
    parts = _DIGITS.split(s)
    return tuple(int(p) if i % 2 else p for i, p in enumerate(parts)) + (s,)


@dataclass(frozen=True)
class TableLayout:
    """The columns of the three tables of one sweep (small: sent along with every run).

    Attributes:
        swept: The swept (and designed) dotted paths, one column each in every table, in
            sweep order.
        exposure_columns: The model's per agent x exposure columns.
        ticks: Whether the per-tick table is written.
        texts: For the paths whose values are mappings or lists: the short text written for
            each value, keyed by its canonical JSON
            (:attr:`culture_sim.scenario.design.PointTexts.values`); scalar values are
            written as they are.
    """

    swept: tuple[str, ...]
    exposure_columns: tuple[str, ...]
    ticks: bool = False
    texts: Mapping[str, Mapping[str, str]] = field(default_factory=dict)

    def values(self, point: Mapping) -> list:
        """The cells of the swept columns for a run at ``point``."""
        return [
            _point_text(self.texts[p], point.get(p)) if p in self.texts else point.get(p)
            for p in self.swept
        ]

    def header(self, table: str) -> str:
        """The header line of ``table`` (``exposures``, ``runs`` or ``ticks``)."""
        if table == "exposures":
            return _line([*ID_COLUMNS, *self.swept, *self.exposure_columns])
        if table == "runs":
            return _line([*ID_COLUMNS, *self.swept, *RUN_COLUMNS])
        if table == "ticks":
            return _line([*ID_COLUMNS, *self.swept, *TICK_COLUMNS])
        if table in DIFFUSION_TABLES:
            return _line([*ID_COLUMNS, *self.swept, *DIFFUSION_TABLES[table]])
        raise ValueError(f"unknown table {table!r}")

    def tables(self) -> tuple[str, ...]:
        """The tables this sweep writes."""
        return tuple(t for t in TABLES if self.ticks or t != "ticks")


class Lines:
    """CSV lines made chunk by chunk each time they are read, never held as one text.

    A large run's rows would take about as much memory as text as they do as records; the
    folder writes the chunks as they are made (:meth:`ResultsFolder.write`). Sent to another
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


def _chunks(text: str | Lines) -> Iterable[str]:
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


def _point_text(texts: Mapping[str, str], value) -> str:
    """The short text of a swept mapping or list (its JSON if the sweep did not list it)."""
    key = json.dumps(value, sort_keys=True, separators=(",", ":"), default=str)
    return texts.get(key, key)


def _prefix(spec, layout: TableLayout) -> list:
    point_id = getattr(spec, "point_id", None)
    return [spec.run_id, spec.replicate, spec.seed, point_id, *layout.values(spec.point or {})]


#: Rows formatted at once by :func:`_sorted_lines` (bounds the memory of their fields).
LINES_CHUNK = 65536


def _sorted_lines(prefix: list, rows, columns: Sequence[str], by: Sequence[str]) -> Lines:
    """The CSV lines of one run's ``rows``, sorted by agent, then by the columns ``by``.

    ``rows``: dicts, a :class:`~culture_sim.model.rows.ColumnRows` whose columns are read
    as they are (no dict per row), or a mapping of columns. Agents sort by
    :func:`natural_key`; the sort is stable. The same text as one :func:`_line` per sorted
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
        yield _lines(prefix, [take(order[lo : lo + LINES_CHUNK]) for take in cols])


def _table_lines(prefix: list, rows, columns: Sequence[str]) -> str | Lines:
    """The CSV lines of ``rows`` in their order.

    ``rows``: dicts, or a :class:`~culture_sim.model.rows.ColumnRows` whose columns are read
    as they are, :data:`LINES_CHUNK` rows at a time, as :class:`Lines`.
    """
    table = getattr(rows, "columns", None)
    if table is None:
        rows = list(rows)
        return _lines(prefix, [[r.get(c) for r in rows] for c in columns])
    n = len(rows)

    def chunks():
        for lo in range(0, n, LINES_CHUNK):
            hi = min(n, lo + LINES_CHUNK)
            yield _lines(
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
    runs = _line([*prefix, "ok", "", f"{wall_s:.3f}", *(summary.get(c) for c in SUMMARY_COLUMNS)])
    extra = getattr(records, "tables", None) or {}
    diffusion = {
        t: _table_lines(prefix, extra.get(t, ()), cols) for t, cols in DIFFUSION_TABLES.items()
    }
    return RunOutput(spec.run_id, True, "", exposures, runs, ticks, **diffusion)


def failed_run(spec, layout: TableLayout, message: str, wall_s: float | None) -> RunOutput:
    """The ``runs.csv`` line of a run that failed (no rows in the other tables)."""
    message = cell(message)
    wall = "" if wall_s is None else f"{wall_s:.3f}"
    runs = _line(
        [*_prefix(spec, layout), "failed", message, wall, *([None] * len(SUMMARY_COLUMNS))]
    )
    return RunOutput(spec.run_id, False, message, "", runs, "")


# --- the folder -----------------------------------------------------------------------------
def _run_id_of(line: bytes) -> int | None:
    head = line.split(b",", 1)[0]
    try:
        return int(head)
    except ValueError:
        return None


def check_empty(path: str | os.PathLike, resume: bool = False) -> None:
    """Raise :class:`ResultsFolderError` if ``path`` is a non-empty folder and not ``resume``.

    The lock file of an earlier writer (:data:`LOCK_NAME`) alone does not count.
    """
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise ResultsFolderError(f"results folder {path} is a file, not a folder")
    existing = (
        sorted(p.name for p in path.iterdir() if p.name != LOCK_NAME) if path.is_dir() else []
    )
    if existing and not resume:
        raise ResultsFolderError(
            f"results folder {path} is not empty ({', '.join(existing[:4])}"
            f"{', ...' if len(existing) > 4 else ''}); use --resume to complete it or "
            "choose another --out folder"
        )


def shorten(text, limit: int = 200) -> str:
    """``text`` quoted for a message, cut to ``limit`` characters (a 4 KB path is not echoed)."""
    text = repr(str(text))
    return text if len(text) <= limit else text[: limit - 4] + "...'"


def resolve_results_folder(out_dir, name: str, parent: str | os.PathLike = "reports") -> Path:
    """The results folder, resolved and confined, before anything is written.

    Without ``out_dir`` the folder is ``parent/name``; with it, ``out_dir`` itself. Either
    way the folder must resolve (``..`` and symbolic links followed) to a folder strictly
    inside the folder it is named in: a name ``..`` or ``--out new/..`` would otherwise
    write into the current folder, over whatever it holds.

    Raises:
        ResultsFolderError: The folder resolves outside (or onto) its parent.
    """
    given = Path(parent) / name if out_dir is None else Path(out_dir)
    what = f"the scenario name {shorten(name)}" if out_dir is None else f"--out {shorten(out_dir)}"
    try:
        home = given.parent.resolve()
        where = given.resolve()
        with contextlib.suppress(FileNotFoundError, NotADirectoryError):
            os.lstat(where)  # a name too long, a folder that cannot be searched...
    except (RuntimeError, OSError) as exc:  # a link loop, a name too long, a deleted folder
        cause = "a loop of symbolic links" if isinstance(exc, RuntimeError) else exc.strerror
        raise ResultsFolderError(
            f"{what} gives a results folder that cannot be resolved ({cause}); give a plain "
            "folder name"
        ) from None
    if where == home or home not in where.parents:
        raise ResultsFolderError(
            f"{what} gives the results folder {given}, which resolves to {where}, outside "
            f"the folder {home} it is named in; give a plain folder name"
            + (" (--out DIR)" if out_dir is None else "")
        )
    return where


class FolderLock:
    """An exclusive lock on a results folder, held for the whole life of a run or resume.

    ``fcntl.flock`` on :data:`LOCK_NAME` inside the folder: released by the kernel when the
    holder ends, however it ends (a killed driver leaves no stale lock). The file records who
    holds it (process id, host, start time) so that a second writer can name the holder.
    Where ``fcntl`` does not exist (Windows) the folder is not locked.

    Args:
        path: The results folder (created, with its parents, if missing).
        wait: Wait for the holder to end instead of raising.
        waiting: Called with the holder's description before waiting.
        then: The end of the message when another process holds the lock.

    Raises:
        ResultsFolderError: Another process holds the lock (and not ``wait``).
    """

    def __init__(
        self,
        path: str | os.PathLike,
        wait: bool = False,
        waiting: Callable[[str], None] | None = None,
        then: str = "before resuming, or choose another --out folder",
    ):
        self.path = Path(path)
        self.created = not self.path.exists()
        self.path.mkdir(parents=True, exist_ok=True)
        self.file = self.path / LOCK_NAME
        self.made_file = not os.path.lexists(self.file)
        self._fh = open_existing(self.file, "r+")  # held until release(); never a link
        try:
            import fcntl
        except ImportError:  # not POSIX: no lock
            return
        try:
            fcntl.flock(self._fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            self._fh.seek(0)
            holder = self._fh.read(200).strip() or "another process"  # what a holder wrote
            if not wait:
                self._fh.close()
                raise ResultsFolderError(
                    f"results folder {self.path} is being written by {holder}; wait for it "
                    f"to end (or stop it) {then}"
                ) from None
            if waiting is not None:
                waiting(holder)
            fcntl.flock(self._fh.fileno(), fcntl.LOCK_EX)
        self._fh.seek(0)
        self._fh.truncate()
        self._fh.write(f"culture-sim process {os.getpid()} on {platform.node()} since {now()}\n")
        self._fh.flush()

    def release(self, remove_folder: bool = False) -> None:
        """Release the lock; ``remove_folder``: also remove what we created (lock file, folder)."""
        if self._fh is None:
            return
        self._fh.close()
        self._fh = None
        if remove_folder and self.made_file:
            self.file.unlink(missing_ok=True)
        if remove_folder and self.created:
            try:
                self.path.rmdir()
            except OSError:
                pass


class ResultsFolder:
    """The CSV tables of one sweep in ``path``: open (fresh or resumed), append runs, finalize.

    Args:
        path: The results folder.
        layout: The tables' columns.
    """

    def __init__(self, path: str | os.PathLike, layout: TableLayout):
        self.path = Path(path)
        self.layout = layout
        self._files: dict[str, io.BufferedWriter] = {}

    def file(self, table: str) -> Path:
        """Path of ``table``'s CSV file."""
        return self.path / f"{table}.csv"

    # -- opening ----------------------------------------------------------------------------
    def open(self, resume: bool = False, run_ids=None) -> dict[int, bool]:
        """Prepare the folder and return the runs already recorded: ``{run_id: True}``.

        A fresh (missing or empty) folder gets the headers. A non-empty folder is an error
        unless ``resume``; then it is checked against its journal (:meth:`_repair`): only
        runs whose rows are intact in every table are kept; every other row is removed.

        Args:
            resume: Complete the folder instead of requiring it empty.
            run_ids: The run ids of this sweep, if known: rows of any other id are dropped.

        Raises:
            ResultsFolderError: The folder is not empty (without ``resume``), or its files do
                not have this sweep's columns.
        """
        check_empty(self.path, resume)
        self.path.mkdir(parents=True, exist_ok=True)
        for stale in self.path.glob(f".*{_TMP_SUFFIX}"):
            stale.unlink()
        done: set[int] = set()
        if resume:
            done = self._repair(None if run_ids is None else set(run_ids))
        for table in self.layout.tables():
            f = self.file(table)
            if not f.exists() or f.stat().st_size == 0:
                write_atomic(f, self.layout.header(table).encode(), sync=False)
            self._files[table] = open_existing(f, "ab")  # closed in close()
        self._files["journal"] = open_existing(self.path / JOURNAL_NAME, "ab")
        return dict.fromkeys(sorted(done), True)

    def _check_header(self, table: str, first: bytes) -> None:
        want = self.layout.header(table).encode()
        if first != want:
            raise ResultsFolderError(
                f"{self.file(table)} has the columns {first.decode(errors='replace').strip()!r}"
                f", not this sweep's {want.decode().strip()!r}: it holds another sweep's "
                "results; choose another --out folder"
            )

    def _journal(self) -> dict[int, dict]:
        """The committed runs the journal lists (a half-written last line is ignored)."""
        f = self.path / JOURNAL_NAME
        entries: dict[int, dict] = {}
        if not f.exists():
            return entries
        with open(f, "rb") as fh:
            for line in fh:
                try:
                    entry = json.loads(line)
                    entries[int(entry["run_id"])] = entry
                except (ValueError, KeyError, TypeError):
                    continue
        return entries

    def _blocks(self, table: str) -> tuple[dict[int, list], set[int]]:
        """Per run id: ``[rows, sha256 of its rows]`` of ``table``; and runs not contiguous."""
        f = self.file(table)
        blocks: dict[int, list] = {}
        scattered: set[int] = set()
        if not f.exists():
            return blocks, scattered
        with open(f, "rb") as fh:
            header = fh.readline()
            if not header.endswith(b"\n"):
                return blocks, scattered  # killed while writing the header
            self._check_header(table, header)
            current = None
            for line in fh:
                run_id = _run_id_of(line) if line.endswith(b"\n") else None
                if run_id is None:
                    current = None
                    continue
                if run_id != current and run_id in blocks:
                    scattered.add(run_id)
                block = blocks.setdefault(run_id, [0, hashlib.sha256()])
                block[0] += 1
                block[1].update(line)
                current = run_id
        return {r: [n, h.hexdigest()] for r, (n, h) in blocks.items()}, scattered

    def _ok_in_runs(self) -> set[int]:
        status_at = len(ID_COLUMNS) + len(self.layout.swept)
        ok: set[int] = set()
        f = self.file("runs")
        if not f.exists():
            return ok
        with open(f, "rb") as fh:
            fh.readline()
            for line in fh:
                if not line.endswith(b"\n"):
                    continue
                fields = next(csv.reader([line.decode(errors="replace")]), [])
                if len(fields) > status_at and fields[status_at] == "ok":
                    ok.add(_run_id_of(line))
        return ok

    def _repair(self, run_ids: set[int] | None) -> set[int]:
        """Keep the runs that the journal lists as ``ok`` and whose rows are intact.

        A run is kept when its ``runs.csv`` line says ``ok`` and, in every table, its rows
        are contiguous, as many as the journal counted and with the same sha256 (a table
        truncated, cut or edited loses the run). Runs not of this sweep (``run_ids``) are
        dropped. Every table, and the journal, is then rewritten with the kept runs only;
        the others run again.
        """
        journal = self._journal()
        ok_runs = self._ok_in_runs()
        tables = self.layout.tables()
        found = {t: self._blocks(t) for t in tables}
        keep: set[int] = set()
        for run_id, entry in journal.items():
            if not entry.get("ok") or run_id not in ok_runs:
                continue
            if run_ids is not None and run_id not in run_ids:
                continue
            intact = all(
                run_id not in found[t][1]
                and found[t][0].get(run_id, [0, _EMPTY_SHA]) == list(entry.get(t, [0, _EMPTY_SHA]))
                for t in tables
            )
            if intact:
                keep.add(run_id)
        for table in tables:
            blocks = found[table][0]
            f = self.file(table)
            if f.exists() and set(blocks) - keep or self._has_stray_lines(table, blocks):
                self._rewrite(table, keep)
        lines = [json.dumps(journal[r], sort_keys=True).encode() + b"\n" for r in sorted(keep)]
        self._atomic_write_path(self.path / JOURNAL_NAME, lines)
        return keep

    def _has_stray_lines(self, table: str, blocks: dict) -> bool:
        """Whether ``table`` holds lines not counted in ``blocks`` (half lines, bad ids)."""
        f = self.file(table)
        if not f.exists():
            return False
        counted = sum(n for n, _ in blocks.values())
        with open(f, "rb") as fh:
            if not fh.readline().endswith(b"\n"):
                return True  # a half-written header
            total = 1 + sum(1 for _ in fh)
        return total != counted + 1

    def _rewrite(self, table: str, keep: set[int]) -> None:
        f = self.file(table)

        def kept():
            yield self.layout.header(table).encode()
            with open(f, "rb") as fh:
                first = fh.readline()
                if not first.endswith(b"\n"):
                    return
                for line in fh:
                    if line.endswith(b"\n") and _run_id_of(line) in keep:
                        yield line

        self._atomic_write(table, kept())

    def _atomic_write(self, table: str, chunks: Iterable[bytes]) -> None:
        self._atomic_write_path(self.file(table), chunks)

    def _atomic_write_path(self, target: Path, chunks: Iterable[bytes]) -> None:
        write_atomic(target, chunks)

    # -- writing ----------------------------------------------------------------------------
    def write(self, out: RunOutput) -> None:
        """Append one run: its rows, its ``runs.csv`` line, then its journal entry.

        The journal entry (rows and sha256 per table) is the run's commit mark: a resume
        keeps the run only if every table still holds exactly these rows.
        """
        entry: dict = {"run_id": out.run_id, "ok": out.ok}
        for table in ("exposures", "ticks", *DIFFUSION_TABLES, "runs"):
            if table in self._files:
                fh = self._files[table]
                lines, digest = 0, hashlib.sha256()
                for chunk in _chunks(getattr(out, table)):  # as they are made
                    data = chunk.encode()
                    fh.write(data)
                    lines += data.count(b"\n")
                    digest.update(data)
                fh.flush()
                entry[table] = [lines, digest.hexdigest()]
        fh = self._files["journal"]
        fh.write(json.dumps(entry, sort_keys=True).encode() + b"\n")
        fh.flush()

    def sync(self) -> None:
        """Flush the open tables and the journal to the disk (``fsync``)."""
        for fh in self._files.values():
            fh.flush()
            os.fsync(fh.fileno())

    def close(self) -> None:
        """Flush to the disk and close the open files (the folder stays resumable)."""
        try:
            self.sync()
        finally:
            for fh in self._files.values():
                fh.close()
            self._files = {}

    # -- finishing --------------------------------------------------------------------------
    def finalize(self) -> None:
        """Rewrite every table with its runs in ``run_id`` order, atomically."""
        self.close()
        for table in self.layout.tables():
            self._sort_blocks(table)

    def _sort_blocks(self, table: str) -> None:
        f = self.file(table)
        blocks: dict[int, tuple[int, int]] = {}
        order: list[int] = []
        with open(f, "rb") as fh:
            header = fh.readline()
            pos = fh.tell()
            current, start = None, pos
            for line in fh:
                run_id = _run_id_of(line)
                if run_id is None:
                    raise BatchError(f"{f}: unreadable line at byte {pos}: {line[:60]!r}")
                if run_id != current:
                    if current is not None:
                        self._add_block(f, blocks, order, current, start, pos - start)
                    current, start = run_id, pos
                pos += len(line)
            if current is not None:
                self._add_block(f, blocks, order, current, start, pos - start)
        if order == sorted(order):
            return

        def chunks():
            yield header
            with open(f, "rb") as fh:
                for run_id in sorted(order):
                    offset, size = blocks[run_id]
                    fh.seek(offset)
                    yield fh.read(size)

        self._atomic_write(table, chunks())

    @staticmethod
    def _add_block(f, blocks, order, run_id, offset, size) -> None:
        if run_id in blocks:
            raise BatchError(
                f"{f}: the rows of run {run_id} are not contiguous (the file was "
                "edited or written by two sweeps at once)"
            )
        blocks[run_id] = (offset, size)
        order.append(run_id)


# --- manifest -------------------------------------------------------------------------------
_DEPENDENCIES = (
    "mesa",
    "numpy",
    "networkx",
    "pandas",
    "scipy",
    "numba",
    "pyyaml",
    "pydantic",
    "seaborn",
    "matplotlib",
    "dask",
    "distributed",
)


@functools.cache  # installed versions do not change while a process writes its manifests
def _version(dist: str) -> str | None:
    try:
        return metadata.version(dist)
    except metadata.PackageNotFoundError:
        return None


def content_sha256(content) -> str:
    """sha256 of resolved scenario content, as canonical JSON."""
    text = json.dumps(content, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()


def now() -> str:
    """The current UTC time, ISO 8601 to the second."""
    return _dt.datetime.now(_dt.UTC).replace(microsecond=0).isoformat()


def versions() -> dict:
    """The versions this process runs: the package, Python and the dependencies."""
    return {
        "package": {"name": "culture-sim", "version": __version__},
        "python": sys.version.split()[0],
        "dependencies": {d: _version(d) for d in _DEPENDENCIES if _version(d)},
    }


def manifest_parts(old: Mapping | None) -> list[dict]:
    """The versions of each part of the sweep that ``old`` (a manifest) records.

    A manifest without ``parts`` counts as one part, with its top-level versions.
    """
    if not isinstance(old, Mapping):
        return []
    parts = old.get("parts")
    if isinstance(parts, list) and all(isinstance(p, dict) for p in parts):
        return list(parts)
    keys = ("package", "python", "dependencies")
    return [{"started": old.get("started"), **{k: old.get(k) for k in keys}}]


def version_changes(parts: Sequence[Mapping]) -> list[str]:
    """``name old -> new`` for each version that differs between the last part and now."""
    if not parts:
        return []
    last, mine = parts[-1], versions()

    def flat(v: Mapping) -> dict:
        package = v.get("package") if isinstance(v.get("package"), dict) else {}
        deps = v.get("dependencies") if isinstance(v.get("dependencies"), dict) else {}
        return {"culture-sim": package.get("version"), "python": v.get("python"), **deps}

    before, now_ = flat(last), flat(mine)
    return [
        f"{k} {before.get(k)} -> {now_.get(k)}"
        for k in sorted(set(before) | set(now_))
        if before.get(k) != now_.get(k)
    ]


#: Largest manifest read (it holds the resolved scenario; a scenario file is at most 5 MB).
MAX_MANIFEST_BYTES = 64 * 10**6


def read_manifest(path: str | os.PathLike) -> dict | None:
    """The manifest of a results folder, or ``None`` if it has none (or an unreadable one).

    At most :data:`MAX_MANIFEST_BYTES` are read; a manifest that is not a JSON object is
    unreadable, and a ``scenario`` (or its ``content``) that is not an object is left out.
    """
    f = Path(path) / "manifest.json"
    try:
        with open(f, "rb") as fh:
            data = fh.read(MAX_MANIFEST_BYTES + 1)
        manifest = json.loads(data) if len(data) <= MAX_MANIFEST_BYTES else None
    except (OSError, ValueError, RecursionError):
        return None
    if not isinstance(manifest, dict):
        return None
    scen = manifest.get("scenario")
    if not isinstance(scen, dict):
        manifest.pop("scenario", None)
    elif not isinstance(scen.get("content"), dict):
        scen.pop("content", None)
    return manifest


def incomplete(manifest: Mapping | None, recorded: int) -> str | None:
    """Why a folder holding ``recorded`` runs is not a finished sweep, or ``None`` if it is.

    Examples:
        >>> incomplete({"status": "interrupted", "runs": {"total": 8}}, 3)
        "incomplete: 3 of 8 runs recorded (manifest status 'interrupted')"
        >>> incomplete({"status": "complete", "runs": {"total": 3}}, 3) is None
        True
    """
    if not isinstance(manifest, Mapping):
        return "no readable manifest.json: whether every run is here cannot be told"
    status = manifest.get("status")
    runs = manifest.get("runs") if isinstance(manifest.get("runs"), Mapping) else {}
    total = runs.get("total")
    short = isinstance(total, int) and recorded < total
    if status in ("complete", "failed-runs") and not short:
        return None
    of = f"{recorded} of {total}" if isinstance(total, int) else f"{recorded}"
    return f"incomplete: {of} runs recorded (manifest status {status!r})"


def write_manifest(
    path: str | os.PathLike,
    *,
    scenario: Mapping,
    executor: Mapping,
    runs: Mapping,
    started: str,
    finished: str | None = None,
    resumed: Sequence[str] = (),
    status: str = "running",
    reason: str | None = None,
    earlier_parts: Sequence[Mapping] = (),
) -> Path:
    """Write ``manifest.json`` atomically and return its path.

    Args:
        path: The results folder.
        scenario: ``name``, ``path``, ``sha256`` (of the file), ``content_sha256`` and
            ``content`` (the resolved scenario).
        executor: What ran the runs (``kind``, ``workers``, ``address``...).
        runs: Counts (``total``, ``ok``, ``failed``).
        started: When the sweep first started.
        finished: When it ended (``None`` while running).
        resumed: When it was resumed.
        status: ``running``, ``complete``, ``failed-runs`` or ``interrupted``.
        reason: Why an interrupted sweep stopped (recorded only when given).
        earlier_parts: The versions of the earlier parts of a resumed sweep
            (:func:`manifest_parts`); this part's are added after them under ``parts``.
    """
    mine = versions()
    manifest = {
        **mine,
        "platform": platform.platform(),
        "scenario": dict(scenario),
        "engine": {**dict(executor), "model": _model_engine(scenario.get("content"))},
        "runs": dict(runs),
        "status": status,
        "started": started,
        "resumed": list(resumed),
        "finished": finished,
        "parts": [*earlier_parts, {"started": resumed[-1] if resumed else started, **mine}],
    }
    if reason is not None:
        manifest["reason"] = reason
    folder = Path(path)
    text = json.dumps(manifest, indent=2, sort_keys=False, default=_json_default) + "\n"
    return write_atomic(folder / "manifest.json", text, sync=False)


def _model_engine(content) -> dict | None:
    """The model engine the runs asked for and the one they ran on (CultureModel's rule)."""
    if not isinstance(content, Mapping):
        return None
    from ..engine import resolve_engine

    def generators(node):
        if isinstance(node, Mapping):
            for key, value in node.items():
                if key == "generator" and isinstance(value, str):
                    yield value
                else:
                    yield from generators(value)
        elif isinstance(node, list):
            for value in node:
                yield from generators(value)

    asked = content.get("engine", "auto")
    try:
        used = resolve_engine(asked, list(generators(content)))
    except ValueError:
        used = None
    return {"requested": asked, "used": used}


def _json_default(value):
    if isinstance(value, float) and not math.isfinite(value):
        return repr(value)
    if hasattr(value, "tolist"):
        return value.tolist()
    return str(value)


# --- points and other formats ---------------------------------------------------------------
def _json_cell(value) -> str:
    if isinstance(value, (list, tuple, Mapping)):
        return json.dumps(value, sort_keys=True, separators=(", ", ": "), default=str)
    return cell(value)


def write_points(path: str | os.PathLike, paths: Sequence[str], points: Iterable) -> Path:
    """Write ``points.csv`` atomically: ``point_id, label``, one column per swept path.

    Args:
        path: The results folder.
        paths: Every swept (and designed) path, in order.
        points: ``(point_id, label, {path: value})`` per point; lists and mappings are
            written as JSON.
    """
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["point_id", "label", *paths])
    for point_id, label, values in points:
        w.writerow([point_id, cell(label), *(_json_cell(values.get(p)) for p in paths)])
    folder = Path(path)
    return write_atomic(folder / "points.csv", buf.getvalue(), sync=False)


#: Columns read as text whatever they hold (ids, vectors written as ``20|20|20``).
TEXT_COLUMNS = {
    "agent": str,
    "model": str,
    "source": str,
    "tradition": str,
    "model_tradition": str,
    "lengths": str,
    "label": str,
    "message": str,
    "action": str,
    "state": str,
}


def read_table(path: str | os.PathLike, table: str, columns=None, rows=None):
    """One table of a results folder as a pandas DataFrame, from Parquet or CSV.

    ``table`` is ``exposures``, ``runs``, ``ticks`` or ``points``. Both formats give the same
    frame (the Parquet file was written from the CSV read this way).

    Args:
        path: The results folder.
        table: The table's name.
        columns: Only these columns (default all).
        rows: Only the rows where this boolean array (one entry per row) is true; the CSV
            parser then skips the others without splitting them into cells.

    Raises:
        FileNotFoundError: The folder has neither ``table.parquet`` nor ``table.csv``.
    """
    import numpy as np
    import pandas as pd

    folder = Path(path)
    pq = folder / f"{table}.parquet"
    if pq.is_file():
        frame = pd.read_parquet(pq, columns=columns)
        if rows is not None:
            frame = frame[np.asarray(rows, dtype=bool)].reset_index(drop=True)
        return _booleans(_as_read_from_csv(frame, table))
    f = folder / f"{table}.csv"
    if not f.is_file():
        raise FileNotFoundError(f"{folder} has no {table}.csv or {table}.parquet")
    with open(f, newline="") as fh:
        header = next(csv.reader([fh.readline()]), [])
    dtypes = {c: t for c, t in TEXT_COLUMNS.items() if c in header}
    if table == "points":  # parameter values as written (JSON text or scalars)
        dtypes = {c: str for c in header if c != "point_id"}
    skip = None
    if rows is not None:
        skipped = np.concatenate([[False], ~np.asarray(rows, dtype=bool)])  # row 0: the header

        def skip(i: int) -> bool:
            return i < len(skipped) and bool(skipped[i])

    return _booleans(
        pd.read_csv(f, dtype=dtypes, keep_default_na=True, usecols=columns, skiprows=skip)
    )


def _as_read_from_csv(frame, table: str):
    """A typed frame (as :func:`write_parquet` writes it) as :func:`read_table` reads the CSV.

    Nullable integers become ``int64`` (``float64`` with missing values), texts outside
    :data:`TEXT_COLUMNS` numbers where they all are (pandas' inference of a CSV column), and
    the parameters of ``points`` their text.
    """
    import pandas as pd

    for col in frame.columns:
        s = frame[col]
        if table == "points" and col != "point_id":
            values = s.astype(object).where(s.notna(), None)
            frame[col] = pd.Series([None if v is None else cell(v) for v in values], dtype="str")
        elif isinstance(s.dtype, pd.Int64Dtype):
            frame[col] = s.astype("int64") if not s.isna().any() else s.astype("float64")
        elif isinstance(s.dtype, pd.BooleanDtype) and not s.isna().any():
            frame[col] = s.astype(bool)
        elif isinstance(s.dtype, pd.StringDtype):
            plain = s.astype("str")
            if col not in TEXT_COLUMNS:
                try:
                    plain = pd.to_numeric(s.astype(object).where(s.notna(), None))
                except (ValueError, TypeError):
                    pass
            frame[col] = plain
    return frame


def _booleans(frame):
    """Columns of booleans with empty cells as pandas' nullable booleans (in both formats).

    A CSV column of ``True``/``False`` and empty cells reads as objects with NaN, its Parquet
    copy as objects with None: the nullable dtype makes the two frames equal.
    """
    for col in frame.columns:
        s = frame[col]
        if s.dtype == object and s.isna().any():
            values = s.dropna()
            if len(values) and values.map(lambda v: isinstance(v, bool)).all():
                frame[col] = s.astype("boolean")
    return frame


def write_parquet(path: str | os.PathLike, tables: Sequence[str]) -> list[Path]:
    """Replace ``table.csv`` by ``table.parquet`` for each of ``tables`` (needs pyarrow).

    Each Parquet file holds the table with the documented type of each column
    (:func:`culture_sim.batch.read.read_typed`, docs/results.md); the CSV file is removed once
    the Parquet file is in place.

    Raises:
        BatchError: pyarrow is not installed (``pip install 'culture-sim[parquet]'``).
    """
    try:
        import pyarrow  # noqa: F401 - pandas writes Parquet through it
    except ImportError:
        raise BatchError(
            "output.format: parquet needs pyarrow, which is not installed: "
            "pip install 'culture-sim[parquet]'"
        ) from None
    folder = Path(path)
    swept = swept_types(points_cells(folder))
    written = []
    for table in tables:
        src = folder / f"{table}.csv"
        if not src.is_file():
            continue
        frame = read_typed(src, swept)
        target = folder / f"{table}.parquet"
        buf = io.BytesIO()
        frame.to_parquet(buf, index=False)
        write_atomic(target, buf.getvalue())
        src.unlink()
        written.append(target)
    return written
