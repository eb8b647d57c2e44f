"""The results folder of a sweep: where it is, and its tables appended run by run.

:func:`resolve_results_folder` confines the folder before anything is written;
:class:`ResultsFolder` appends each finished run's blocks (:class:`~.formatting.RunOutput`)
to its tables and flushes them at once: the blocks of ``exposures.csv``, ``ticks.csv`` and
the diffusion tables first, the run's line of ``runs.csv`` next and its journal entry last,
the run's commit mark. On resume the folder is repaired first, and at the end every table is
put in ``run_id`` order (:mod:`.repair`). :func:`write_points` writes ``points.csv``;
:func:`writing` turns the errors of writing into :class:`~.errors.ResultsWriteError`.
"""

from __future__ import annotations

import contextlib
import csv
import errno
import hashlib
import io
import json
import os
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path

from .cells import cell
from .errors import ResultsFolderError, ResultsWriteError, shorten
from .formatting import RunOutput, chunks_of
from .layout import DIFFUSION_TABLES, TableLayout
from .lock import LOCK_NAME
from .repair import JOURNAL_NAME, repair, sort_table
from .safe_io import open_existing, write_atomic

__all__ = [
    "ResultsFolder",
    "check_empty",
    "resolve_results_folder",
    "write_points",
    "writing",
]

_TMP_SUFFIX = ".tmp"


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
        # whether every table holds its runs' blocks in run_id order: a fresh folder whose
        # runs are written in that order (finalize then has nothing to sort)
        self._in_order, self._last_run_id = False, None

    def file(self, table: str) -> Path:
        """Path of ``table``'s CSV file."""
        return self.path / f"{table}.csv"

    # -- opening ----------------------------------------------------------------------------
    def open(self, resume: bool = False, run_ids=None) -> dict[int, bool]:
        """Prepare the folder and return the runs already recorded: ``{run_id: True}``.

        A fresh (missing or empty) folder gets the headers. A non-empty folder is an error
        unless ``resume``; then it is checked against its journal (:func:`~.repair.repair`):
        only runs whose rows are intact in every table are kept; every other row is removed.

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
            done = repair(self.path, self.layout, None if run_ids is None else set(run_ids))
        for table in self.layout.tables():
            f = self.file(table)
            if not f.exists() or f.stat().st_size == 0:
                write_atomic(f, self.layout.header(table).encode(), sync=False)
            self._files[table] = open_existing(f, "ab")  # closed in close()
        self._files["journal"] = open_existing(self.path / JOURNAL_NAME, "ab")
        self._in_order, self._last_run_id = not done, None
        return dict.fromkeys(sorted(done), True)

    # -- writing ----------------------------------------------------------------------------
    def write(self, out: RunOutput) -> None:
        """Append one run: its rows, its ``runs.csv`` line, then its journal entry.

        The journal entry (rows and sha256 per table) is the run's commit mark: a resume
        keeps the run only if every table still holds exactly these rows.
        """
        entry: dict = {"run_id": out.run_id, "ok": out.ok}
        if self._last_run_id is not None and out.run_id <= self._last_run_id:
            self._in_order = False
        self._last_run_id = out.run_id
        for table in ("exposures", "ticks", *DIFFUSION_TABLES, "runs"):
            if table in self._files:
                fh = self._files[table]
                lines, digest = 0, hashlib.sha256()
                for chunk in chunks_of(getattr(out, table)):  # as they are made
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
        """Rewrite every table with its runs in ``run_id`` order, atomically.

        A fresh folder whose runs were written in that order is left as it is.
        """
        in_order = self._in_order
        self.close()
        if in_order:
            return
        for table in self.layout.tables():
            sort_table(self.file(table))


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


#: What to do about a write error, by its cause.
_WRITE_REMEDIES = {
    errno.ENOSPC: "the disk is full: make room",
    errno.EDQUOT: "the disk quota is exceeded: make room",
    errno.EROFS: "the file system is read-only: mount it writable or choose another --out",
    errno.EACCES: "permission denied: make the folder writable or choose another --out",
    errno.EPERM: "not permitted: make the folder writable or choose another --out",
}


def _write_error_message(out: Path, exc: OSError) -> str:
    """The message of a write error: the folder, the file, the cause and what to do."""
    what = exc.strerror or type(exc).__name__
    remedy = _WRITE_REMEDIES.get(exc.errno, "fix the cause")
    path = f"{shorten(exc.filename)}: " if exc.filename else ""
    return (
        f"cannot write the results folder {shorten(out)} ({path}{what}); {remedy}; the runs "
        "written so far are kept: complete it with --resume"
    )


@contextlib.contextmanager
def writing(out: Path):
    """Turn an OSError while writing the results into a :class:`ResultsWriteError`."""
    try:
        yield
    except OSError as exc:
        raise ResultsWriteError(_write_error_message(out, exc)) from exc
