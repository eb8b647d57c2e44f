"""Resuming a results folder: whether it holds this sweep's results, and what is left to do.

``resume=True`` completes an interrupted folder: runs with an ``ok`` line are kept, the rest
(including failed runs) run again, and the files end as those of an uninterrupted sweep. A
folder is resumed only if its manifest says it holds this scenario's results
(:func:`resumable`); a finished folder whose tables are Parquet has nothing left to run
(:func:`finished_parquet`).
"""

from __future__ import annotations

import contextlib
import json
from pathlib import Path

from .errors import ResultsFolderError
from .lock import LOCK_NAME
from .repair import JOURNAL_NAME

__all__ = ["finished_parquet", "resumable"]


def _holds_results(out: Path) -> bool:
    """Whether ``out`` holds any row of a run (not just headers, or half a header)."""
    journal = out / JOURNAL_NAME
    if journal.exists() and journal.stat().st_size > 0:
        return True
    for table in ("runs.csv", "exposures.csv", "ticks.csv"):
        with contextlib.suppress(OSError), open(out / table, "rb") as fh:
            fh.readline()
            if fh.readline():
                return True
    return False


def _own_entries(out: Path) -> list[str]:
    """The names in ``out`` that count as content: not the lock, not a stale temporary."""
    if not out.is_dir():
        return []
    return sorted(
        p.name
        for p in out.iterdir()
        if p.name != LOCK_NAME and not (p.name.startswith(".") and p.name.endswith(".tmp"))
    )


def resumable(out: Path, digest: str, files: dict[str, str], tables=()) -> dict | None:
    """The manifest of a folder to resume, after checking it is this sweep's.

    ``None`` when the folder holds nothing yet (a resume then starts afresh). A folder that
    holds anything else must have a manifest written by this tool for this scenario: only
    the tables' headers of a sweep killed before its manifest was written may lack one.

    Raises:
        ResultsFolderError: Files without a readable manifest of this tool, of another
            scenario, or read from a file (graph file) that has changed since.
    """
    entries = _own_entries(out)
    if not entries:
        return None
    f = out / "manifest.json"
    headers_only = {f"{t}.csv" for t in tables} | {JOURNAL_NAME}
    if not f.exists() and set(entries) <= headers_only and not _holds_results(out):
        return None
    old = _manifest_or_none(f, out)
    _check_ours(old, out, entries)
    scen = old["scenario"]
    if scen["content_sha256"] != digest:
        raise ResultsFolderError(
            f"{out} holds the results of a different scenario (its resolved content differs "
            "from this one's); resume it with the same scenario and --set values, or choose "
            "another --out folder"
        )
    recorded = scen.get("files") if isinstance(scen.get("files"), dict) else {}
    for path, sha in files.items():
        if recorded.get(path) != sha:
            raise ResultsFolderError(
                f"the file {path}, which the scenario reads, has changed since the results "
                f"in {out} were written (its sha256 differs): resuming would mix two "
                "scenarios; restore the file or choose another --out folder"
            )
    return old


def _manifest_or_none(f: Path, out: Path) -> dict | None:
    """The manifest ``f`` of folder ``out`` as read (``None`` when there is none)."""
    try:
        return json.loads(f.read_text(encoding="utf-8"))
    except FileNotFoundError:
        return None
    except (OSError, ValueError, RecursionError) as exc:
        raise ResultsFolderError(
            f"{f} is unreadable ({type(exc).__name__}), so nothing tells which scenario "
            f"the results in {out} are from: it cannot be resumed; choose another --out folder"
        ) from None


def _check_ours(old, out: Path, entries: list[str]) -> None:
    """Raise unless ``old`` is a manifest of this tool that records a scenario's digest."""
    package = old.get("package") if isinstance(old, dict) else None
    scen = old.get("scenario") if isinstance(old, dict) else None
    ours = isinstance(package, dict) and package.get("name") == "culture-sim"
    if not ours or not isinstance(scen, dict) or not isinstance(scen.get("content_sha256"), str):
        raise ResultsFolderError(
            f"{out} holds files ({', '.join(entries[:4])}{', ...' if len(entries) > 4 else ''}) "
            "without a manifest.json written by culture-sim that records the scenario's "
            "content_sha256, so nothing tells which scenario they are from: it cannot be "
            "resumed; choose another --out folder"
        )


def finished_parquet(out: Path, old: dict, tables) -> dict[str, Path] | None:
    """The tables of a finished sweep converted to Parquet, or ``None`` (not such a folder).

    Raises:
        ResultsFolderError: The Parquet sweep had failed runs: they cannot run again in place
            (the CSV tables they would be appended to are gone).
    """
    parquet = {t: out / f"{t}.parquet" for t in tables}
    if not parquet["runs"].is_file() or (out / "runs.csv").exists():
        return None
    if old.get("status") != "complete":
        raise ResultsFolderError(
            f"{out} holds a sweep whose tables were converted to Parquet with status "
            f"{old.get('status')!r}: its runs cannot be completed in place; run the scenario "
            "again in another --out folder"
        )
    return {t: f for t, f in parquet.items() if f.is_file()}
