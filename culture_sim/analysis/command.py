"""``culture-sim analyse``: a results folder locked, its tables computed, then written.

The statistics are :mod:`~culture_sim.analysis.summary`'s (and its siblings'), the report
:mod:`~culture_sim.analysis.report`'s; this module runs them in order and writes their files.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Sequence
from pathlib import Path

from ..batch.cells import cell
from ..batch.errors import ResultsFolderError
from ..batch.lock import FolderLock
from ..batch.safe_io import write_atomic
from ..scenario.design import salib
from .comparisons import comparisons_table
from .folder import AnalysisError, available_measures, run_measures
from .intervals import SEED
from .report import write_report
from .sensitivity import design_of_folder, sensitivity_table
from .summary import summary_table

__all__ = ["analyse"]


def analyse(
    path: str | Path,
    measures: Sequence[str] | None = None,
    seed: int = SEED,
    wait: bool = False,
    note=None,
) -> dict[str, Path]:
    """Write the statistics of a results folder into it; return the files written.

    The folder is locked while it is read and written (as a run locks it): a folder that a
    run is still writing is refused, or waited for with ``wait``.

    Args:
        path: The results folder.
        measures: Measures to analyse (default: every one the folder has).
        seed: Seed of every bootstrap (:data:`SEED`).
        wait: Wait for the process writing the folder to end instead of refusing.
        note: Called with what the user should know (waiting, an incomplete folder).

    Raises:
        AnalysisError: Not a results folder, a folder being written, repeated run ids,
            infinite values, or an unknown measure (nothing is written).
    """
    folder = Path(path)
    if not any((folder / f"runs.{ext}").is_file() for ext in ("csv", "parquet")):
        raise AnalysisError(
            f"{folder}: expected a results folder with runs.csv (written by culture-sim run)"
        )
    say = note or (lambda text: None)
    try:
        lock = FolderLock(
            folder,
            wait=wait,
            waiting=lambda holder: say(f"waiting for {holder} to finish writing {folder}"),
            then="and analyse again, or give --wait to wait for it",
        )
    except ResultsFolderError as e:
        raise AnalysisError(str(e)) from None
    except OSError as e:
        raise AnalysisError(f"{folder}: cannot lock the folder to write into it ({e})") from None
    try:
        return _analyse(folder, measures, seed, say)
    finally:
        lock.release()


def _analyse(path: Path, measures, seed: int, say) -> dict[str, Path]:
    """:func:`analyse` once the folder is locked: every table computed, then written."""
    folder = run_measures(path)
    if folder.state:
        say(f"{path}: {folder.state}; the statistics cover the runs recorded")
    available = available_measures(folder)
    if measures:
        unknown = [m for m in measures if m not in available]
        if unknown:
            raise AnalysisError(f"--measure {unknown[0]}: expected one of {', '.join(available)}")
        chosen = list(dict.fromkeys(measures))
    else:
        chosen = [m for m in available if folder.runs[m].notna().any()]
    design = design_of_folder(folder)
    sobol_or_morris = design is not None and design.kind in ("sobol", "morris")
    if sobol_or_morris:
        try:
            salib("SALib", design.kind)
        except ValueError as e:  # ScenarioError: the extra is missing
            raise AnalysisError(f"{folder.path}: {e}") from None
    summary = summary_table(folder, chosen, seed)
    comps = comparisons_table(folder, chosen, design is not None and design.kind != "grid", seed)
    sens = sensitivity_table(folder, design, chosen, seed) if sobol_or_morris else None
    out = folder.path
    files: dict[str, Path] = {"summary": _write_csv(summary, out / "summary.csv")}
    files["comparisons"] = _write_csv(comps, out / "comparisons.csv")
    if sens is not None:
        files["sensitivity"] = _write_csv(sens, out / "sensitivity.csv")
    files.update(write_report(folder, design, chosen, summary, comps, sens, seed))
    return files


def _write_csv(frame, path: Path) -> Path:
    """Write a table atomically, cells as in the results tables (empty for NaN)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(list(frame.columns))
    for row in frame.itertuples(index=False, name=None):
        w.writerow([cell(None if _missing(v) else v) for v in row])
    return write_atomic(path, buf.getvalue(), sync=False)


def _missing(v) -> bool:
    return isinstance(v, float) and math.isnan(v)
