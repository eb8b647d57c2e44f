"""Rewriting the tables of a results folder in place: the repair on resume, the sort at the end.

While a sweep runs, each table holds its runs' blocks in completion order, and a line in the
journal (:data:`JOURNAL_NAME`) is the commit mark of a run. An interrupted sweep leaves at
most one unfinished block at the end of each file (plus a half-written line):
:func:`repair` keeps the runs that the journal lists whole and rewrites every table without
the rest. :func:`sort_table` rewrites a finished table with its blocks in ``run_id`` order.
Both write a temporary file and rename it over the original (atomic on POSIX) and hold an
index of blocks, never the rows, in memory.
"""

from __future__ import annotations

import csv
import hashlib
import json
from pathlib import Path

from .errors import BatchError, ResultsFolderError
from .layout import ID_COLUMNS, TableLayout
from .safe_io import write_atomic

__all__ = ["JOURNAL_NAME", "repair", "sort_table"]

#: The journal of a results folder: one JSON line per committed run (see :func:`repair`).
JOURNAL_NAME = ".culture-sim.journal"
_EMPTY_SHA = hashlib.sha256(b"").hexdigest()


def _run_id_of(line: bytes) -> int | None:
    head = line.split(b",", 1)[0]
    try:
        return int(head)
    except ValueError:
        return None


def _table_file(path: Path, table: str) -> Path:
    return path / f"{table}.csv"


def _check_header(f: Path, layout: TableLayout, table: str, first: bytes) -> None:
    want = layout.header(table).encode()
    if first != want:
        raise ResultsFolderError(
            f"{f} has the columns {first.decode(errors='replace').strip()!r}"
            f", not this sweep's {want.decode().strip()!r}: it holds another sweep's "
            "results; choose another --out folder"
        )


def _journal(path: Path) -> dict[int, dict]:
    """The committed runs the journal lists (a half-written last line is ignored)."""
    f = path / JOURNAL_NAME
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


def _blocks(path: Path, layout: TableLayout, table: str) -> tuple[dict[int, list], set[int]]:
    """Per run id: ``[rows, sha256 of its rows]`` of ``table``; and runs not contiguous."""
    f = _table_file(path, table)
    blocks: dict[int, list] = {}
    scattered: set[int] = set()
    if not f.exists():
        return blocks, scattered
    with open(f, "rb") as fh:
        header = fh.readline()
        if not header.endswith(b"\n"):
            return blocks, scattered  # killed while writing the header
        _check_header(f, layout, table, header)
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


def _ok_in_runs(path: Path, layout: TableLayout) -> set[int]:
    status_at = len(ID_COLUMNS) + len(layout.swept)
    ok: set[int] = set()
    f = _table_file(path, "runs")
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


def repair(path: Path, layout: TableLayout, run_ids: set[int] | None) -> set[int]:
    """Keep the runs that the journal lists as ``ok`` and whose rows are intact.

    A run is kept when its ``runs.csv`` line says ``ok`` and, in every table, its rows
    are contiguous, as many as the journal counted and with the same sha256 (a table
    truncated, cut or edited loses the run). Runs not of this sweep (``run_ids``) are
    dropped. Every table, and the journal, is then rewritten with the kept runs only;
    the others run again.

    Raises:
        ResultsFolderError: A table does not have this sweep's columns.
    """
    journal = _journal(path)
    ok_runs = _ok_in_runs(path, layout)
    tables = layout.tables()
    found = {t: _blocks(path, layout, t) for t in tables}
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
        f = _table_file(path, table)
        if f.exists() and set(blocks) - keep or _has_stray_lines(f, blocks):
            _rewrite(f, layout.header(table).encode(), keep)
    lines = [json.dumps(journal[r], sort_keys=True).encode() + b"\n" for r in sorted(keep)]
    write_atomic(path / JOURNAL_NAME, lines)
    return keep


def _has_stray_lines(f: Path, blocks: dict) -> bool:
    """Whether the table ``f`` holds lines not counted in ``blocks`` (half lines, bad ids)."""
    if not f.exists():
        return False
    counted = sum(n for n, _ in blocks.values())
    with open(f, "rb") as fh:
        if not fh.readline().endswith(b"\n"):
            return True  # a half-written header
        total = 1 + sum(1 for _ in fh)
    return total != counted + 1


def _rewrite(f: Path, header: bytes, keep: set[int]) -> None:
    """Rewrite the table ``f`` with its ``header`` and the lines of the runs ``keep``."""

    def kept():
        yield header
        with open(f, "rb") as fh:
            first = fh.readline()
            if not first.endswith(b"\n"):
                return
            for line in fh:
                if line.endswith(b"\n") and _run_id_of(line) in keep:
                    yield line

    write_atomic(f, kept())


def sort_table(f: Path) -> None:
    """Rewrite the table ``f`` with its runs' blocks in ``run_id`` order (if they are not).

    Raises:
        BatchError: A line without a run id, or a run whose rows are not contiguous.
    """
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
                    _add_block(f, blocks, order, current, start, pos - start)
                current, start = run_id, pos
            pos += len(line)
        if current is not None:
            _add_block(f, blocks, order, current, start, pos - start)
    if order == sorted(order):
        return

    def chunks():
        yield header
        with open(f, "rb") as fh:
            for run_id in sorted(order):
                offset, size = blocks[run_id]
                fh.seek(offset)
                yield fh.read(size)

    write_atomic(f, chunks())


def _add_block(f, blocks, order, run_id, offset, size) -> None:
    if run_id in blocks:
        raise BatchError(
            f"{f}: the rows of run {run_id} are not contiguous (the file was "
            "edited or written by two sweeps at once)"
        )
    blocks[run_id] = (offset, size)
    order.append(run_id)
