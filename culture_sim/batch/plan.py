"""What a sweep runs: the run specifications of a scenario and how to execute one.

The scenario layer expands the scenario into small picklable run specifications
(``RunSpec``: run id, replicate, seed, swept values, resolved content); :func:`sweep_of`
gathers them, with what the results folder records of the sweep (its points, the files its
runs read), into a :class:`Sweep`.
"""

from __future__ import annotations

import hashlib
import os
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from ..model.model import EXPOSURE_COLUMNS
from ..scenario.build import execute_run
from ..scenario.design import point_texts
from ..scenario.load import load_scenario
from ..scenario.runs import expand_runs
from .layout import TableLayout

__all__ = ["Sweep", "file_sha256", "sweep_of"]


@dataclass
class Sweep:
    """A sweep ready to run: the run specifications and how to execute one.

    :func:`sweep_of` builds one from a scenario; tests and programs may build their own.

    Attributes:
        name: The scenario's name (default results folder ``reports/<name>``).
        runs: Run specifications (``run_id``, ``replicate``, ``seed``, ``point``), any
            iterable; consumed lazily.
        run_fn: ``run_fn(spec) -> RunRecords``, a picklable top-level function.
        swept: The swept dotted paths (columns after ``point_id``), in sweep order.
        ticks: Whether ``ticks.csv`` is written.
        content: The resolved scenario (recorded in the manifest; its hash guards resume).
        source: The scenario file, if any.
        sha256: sha256 of the scenario file's bytes, if any.
        n_runs: Number of runs (for the progress bar), if known.
        exposure_columns: The model's per agent x exposure columns.
        files: ``{path: sha256}`` of every file the runs read (graph files): a resume
            refuses to continue when one of them has changed.
        points: ``(point_id, label, {path: value})`` of every point, for ``points.csv``
            (``None``: no points.csv).
        paths: Every swept or designed path (the columns of ``points.csv``).
        format: ``csv`` or ``parquet`` (the tables are converted at the end).
        texts: The short texts of the swept values that are mappings or lists
            (:attr:`TableLayout.texts`), written in their columns instead of the values.
    """

    name: str
    runs: Iterable
    run_fn: Callable
    swept: Sequence[str] = ()
    ticks: bool = False
    content: dict = field(default_factory=dict)
    source: str | None = None
    sha256: str | None = None
    n_runs: int | None = None
    exposure_columns: Sequence[str] | None = None
    files: dict[str, str] = field(default_factory=dict)
    points: Sequence | None = None
    paths: Sequence[str] = ()
    format: str = "csv"
    texts: dict[str, dict[str, str]] = field(default_factory=dict)

    def layout(self) -> TableLayout:
        """The columns of this sweep's tables."""
        cols = EXPOSURE_COLUMNS if self.exposure_columns is None else self.exposure_columns
        return TableLayout(tuple(self.swept), tuple(cols), bool(self.ticks), dict(self.texts))


def _dump(scenario) -> dict:
    if hasattr(scenario, "model_dump"):
        return scenario.model_dump(mode="json")
    if isinstance(scenario, dict):
        return dict(scenario)
    return dict(vars(scenario))


def sweep_of(scenario, run_fn: Callable | None = None, overrides=None) -> Sweep:
    """The :class:`Sweep` of a scenario file or loaded scenario (``load_scenario``)."""
    if isinstance(scenario, Sweep):
        if run_fn is not None:
            scenario.run_fn = run_fn
        return scenario
    if isinstance(scenario, (str, os.PathLike)):
        scenario = load_scenario(str(scenario), list(overrides or []))
    runs = expand_runs(scenario)
    paths = list(runs[0].point) if runs else list(getattr(scenario, "sweep", None) or {})
    points, texts = _points_of(runs)
    output = getattr(scenario, "output", None)
    return Sweep(
        name=scenario.name,
        runs=runs,
        run_fn=run_fn or execute_run,
        swept=paths,
        texts={p: t for p, t in texts.items() if not all(_scalar(v.get(p)) for _, _, v in points)},
        ticks=bool(getattr(output, "ticks", False)),
        content=_dump(scenario),
        source=getattr(scenario, "source", None),
        sha256=getattr(scenario, "sha256", None),
        n_runs=len(runs),
        files=_referenced_files(runs),
        points=points,
        paths=paths,
        format=getattr(output, "format", "csv"),
    )


def _scalar(value) -> bool:
    return value is None or isinstance(value, (bool, int, float, str))


def _points_of(runs) -> tuple[list[tuple[int, str, dict]], dict[str, dict[str, str]]]:
    """``(point_id, label, point)`` of every point of the runs, and the values' short texts.

    The labels and texts are :func:`culture_sim.scenario.design.point_texts`'s.
    """
    seen: dict[int, dict] = {}
    for spec in runs:
        seen.setdefault(spec.point_id, spec.point)
    ids = sorted(seen)
    texts = point_texts([seen[k] for k in ids], ids)
    points = [(k, label, seen[k]) for k, label in zip(ids, texts.labels, strict=True)]
    return points, texts.values


def _referenced_files(runs) -> dict[str, str]:
    """sha256 of every graph file the runs read (their paths are absolute after expansion)."""
    files: dict[str, str] = {}
    for spec in runs:
        graph = (spec.scenario or {}).get("graph") or {}
        path = graph.get("path") if graph.get("kind") == "file" else None
        if path and path not in files:
            files[path] = file_sha256(path) or "missing"
    return files


def file_sha256(path: str | None) -> str | None:
    """sha256 of a file's bytes; ``None`` without a path or a file there."""
    if not path or not Path(path).is_file():
        return None
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()
