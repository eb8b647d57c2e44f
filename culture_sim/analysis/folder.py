"""What ``culture-sim analyse`` reads from a results folder: every completed run's measures.

:func:`run_measures` reads ``runs.csv`` (or ``runs.parquet``), ``points.csv``, the manifest and
``exposures.csv`` into a :class:`Folder`: one row per completed run with its measures
(:data:`MEASURES`: the run-level columns of ``runs.csv`` and, from ``exposures.csv``, the
imitators' error and library size in their last learning exposure). A folder that is not one
this tool wrote, repeated run ids or infinite values raise :class:`AnalysisError`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from ..batch.frames import read_table
from ..batch.manifest import incomplete, read_manifest
from ..scenario.design import point_labels

__all__ = [
    "AnalysisError",
    "Measure",
    "MEASURES",
    "WHY_MISSING",
    "CENSORED_AT_RUN_LENGTH",
    "Folder",
    "run_measures",
    "measure_of",
    "available_measures",
    "learning_exposures",
    "run_length",
    "missing_values",
]

INF = math.inf


class AnalysisError(ValueError):
    """A folder or measure that cannot be analysed (the command line exits with code 2)."""


@dataclass(frozen=True)
class Measure:
    """A per-run measure.

    Attributes:
        name: Its name (a ``runs.csv`` column, or derived from ``exposures.csv``).
        bounds: The values it can take (intervals are kept inside).
        meaning: One line for the report.
    """

    name: str
    bounds: tuple[float, float]
    meaning: str


#: Known measures (any other numeric ``runs.csv`` column is analysed too, unbounded).
MEASURES: dict[str, Measure] = {
    m.name: m
    for m in (
        Measure("final_error", (0, INF), "mean error of the imitators in their last exposure"),
        Measure("library_size", (0, INF), "mean library keys of the imitators at the end"),
        Measure(
            "final_shape_disparity_to_origin",
            (0, 1),
            "mean shape disparity of the imitators' last behaviour to the origin's",
        ),
        Measure(
            "final_action_identity_to_origin",
            (0, 1),
            "mean share of the imitators' last actions equal to the origin's",
        ),
        Measure("converged_tick", (0, INF), "first tick from which every imitator is periodic"),
        Measure("traditions", (0, INF), "behaviour classes among the imitators at the end"),
        Measure("diversity_shannon", (0, INF), "Shannon index of the classes"),
        Measure("diversity_simpson", (0, 1), "Gini-Simpson index of the classes"),
        Measure("consensus", (0, 1), "share of the agents in the largest class"),
        Measure("majority_share", (0, 1), "share of the imitators in the majority class"),
        Measure("spread_share", (0, 1), "share of the imitators reached by the tradition"),
        Measure("acquisition_distance_rho", (-1, 1), "rank correlation of distance and time"),
        Measure("stable_tick", (0, INF), "first tick from which every imitator stays periodic"),
        Measure("consensus_tick", (0, INF), "first tick from which the agents agree"),
        Measure(
            "t50",
            (0, INF),
            "first exposure at which at least half of the imitators perform the behaviour "
            "(of those a demonstrator reaches; the share now, not cumulative)",
        ),
        Measure(
            "t50_acquired",
            (0, INF),
            "first exposure by which at least half of the reachable imitators have acquired "
            "the behaviour at least once (cumulative)",
        ),
        Measure(
            "spread_radius", (0, INF), "largest distance of an imitator that acquired a tradition"
        ),
    )
}
#: Why a measure is empty in a run (the report says it when some runs have no value).
WHY_MISSING = {
    "t50": "the share of imitators performing a seeded behaviour never reached one half",
    "t50_acquired": "fewer than half of the reachable imitators ever acquired it",
    "converged_tick": "not every imitator became periodic within the run",
    "stable_tick": "not every imitator stayed periodic within the run",
    "consensus_tick": "the imitators did not come to agree within the run",
    "spread_radius": "no imitator acquired a seeded behaviour",
    "acquisition_distance_rho": "too few acquisitions, or all at one distance or time",
    "spread_share": "no imitator is reached by a demonstrator",
}
#: Times in exposures that are empty when the event never happened: for sensitivity indices
#: (a value at every point) an empty one counts as the run's length in exposures (censored).
CENSORED_AT_RUN_LENGTH = ("t50", "t50_acquired")
#: runs.csv columns that are not measures.
_NOT_MEASURES = {"run_id", "replicate", "seed", "point_id", "wall_s", "n_agents", "n_edges"}
#: exposures.csv columns behind the derived measures.
_FROM_EXPOSURES = {
    "final_error": "error",
    "library_size": "library_keys",
    "final_shape_disparity_to_origin": "shape_disparity_to_origin",
    "final_action_identity_to_origin": "action_identity_to_origin",
}


@dataclass
class Folder:
    """What :func:`analyse` reads from a results folder.

    Attributes:
        path: The folder.
        runs: One row per completed run: ``run_id, point_id, replicate``, ``seed`` (where
            ``runs.csv`` has it) and every measure.
        points: ``points.csv`` (``point_id, label`` and the parameters).
        parameters: The swept and designed paths.
        content: The resolved scenario from the manifest (``None`` if missing).
        failed: Runs that failed (left out).
        state: Why the folder is not a finished sweep (``None`` if it is).
        shared_seeds: Whether runs of different points share seeds (common random numbers).
        agents: Each run's ``n_agents`` (``None`` if ``runs.csv`` has no such column).
    """

    path: Path
    runs: object
    points: object
    parameters: list[str]
    content: dict | None
    failed: int
    state: str | None = None
    shared_seeds: bool = False
    agents: object = None


def learning_exposures(content: dict | None) -> int | None:
    """The learning exposures of a resolved scenario (``None`` where it does not say)."""
    return int(content["exposures"]) if content and "exposures" in content else None


def run_measures(path: str | Path) -> Folder:
    """Every per-run measure of a results folder (completed runs only).

    Raises:
        AnalysisError: Not a results folder (no runs table).
    """
    folder = Path(path)
    runs, content, failed, state = _completed_runs(folder)
    try:
        points = _read_table(folder, "points")
    except FileNotFoundError:
        points = None
    swept_cols = _swept_columns(runs)
    if "point_id" not in runs or runs["point_id"].isna().all():
        keys = runs[swept_cols].astype(str).agg("|".join, axis=1) if swept_cols else None
        codes = pd.factorize(keys)[0] if keys is not None else np.zeros(len(runs), int)
        runs = runs.assign(point_id=codes)
    if points is None:
        points = _points_of(runs, swept_cols)
    parameters = [c for c in points.columns if c not in ("point_id", "label")]
    keep = ["run_id", "point_id", "replicate"] + (["seed"] if "seed" in runs else [])
    numeric = [
        c
        for c in runs.columns
        if c not in _NOT_MEASURES
        and c not in swept_cols
        and c not in ("status", "message")
        and pd.api.types.is_numeric_dtype(runs[c])
    ]
    table = runs[keep + numeric].copy()
    _check_finite(folder, "runs", table, numeric)
    derived = _exposure_measures(folder, content)
    if derived is not None:
        table = table.merge(derived, on="run_id", how="left")
    shared = "seed" in runs and bool((runs.groupby("seed")["point_id"].nunique() > 1).any())
    agents = runs["n_agents"].to_numpy(float) if "n_agents" in runs else None
    table = table.reset_index(drop=True)
    return Folder(folder, table, points, parameters, content, failed, state, shared, agents)


def _points_of(runs, swept_cols: list[str]):
    """The points table of a folder without ``points.csv``: from the runs' swept columns."""
    first = runs.drop_duplicates("point_id").sort_values("point_id")
    values = first[swept_cols].itertuples(index=False, name=None)
    return pd.DataFrame(
        {
            "point_id": first["point_id"].to_numpy(),
            "label": point_labels([dict(zip(swept_cols, v, strict=True)) for v in values]),
            **{c: first[c].to_numpy() for c in swept_cols},
        }
    )


def _completed_runs(folder: Path) -> tuple:
    """``(runs, content, failed, state)``: the completed runs of ``runs.csv``, checked.

    ``content``: the manifest's resolved scenario; ``failed``: how many runs did not
    complete; ``state``: why the folder is not a finished sweep (``None`` if it is).

    Raises:
        AnalysisError: No runs table, or no completed run in it.
    """
    try:
        runs = _read_table(folder, "runs")
    except FileNotFoundError:
        raise AnalysisError(
            f"{folder}: expected a results folder with runs.csv (written by culture-sim run)"
        ) from None
    _check_run_ids(folder, runs)
    manifest = read_manifest(folder)
    content = ((manifest or {}).get("scenario") or {}).get("content")
    state = incomplete(manifest, len(runs))
    failed = int((runs["status"] != "ok").sum()) if "status" in runs else 0
    if "status" in runs:
        runs = runs[runs["status"] == "ok"]
    if runs.empty or "run_id" not in runs:
        raise AnalysisError(f"{folder}: runs.csv holds no completed run: nothing to analyse")
    return runs, content, failed, state


def _check_run_ids(folder: Path, runs) -> None:
    """Refuse a runs table whose ``run_id`` is missing or repeated (rows copied by hand)."""
    if "run_id" not in runs:
        raise AnalysisError(f"{folder / 'runs.csv'}: expected a run_id column")
    counts = runs["run_id"].value_counts(sort=False)
    twice = counts[counts > 1]
    if len(twice):
        rid, k = twice.index[0], int(twice.iloc[0])
        raise AnalysisError(
            f"{folder / 'runs.csv'}: run_id {rid} appears {k} times ({len(twice)} run id(s) "
            "repeated); expected one row per run (culture-sim run --resume repairs the tables)"
        )


def _check_finite(folder: Path, table: str, frame, columns) -> None:
    """Refuse infinite values in ``columns`` (an empty cell is a missing value, not these)."""
    for c in columns:
        if not pd.api.types.is_numeric_dtype(frame[c]):
            continue
        values = frame[c].to_numpy(float)
        bad = np.isinf(values)
        if bad.any():
            k = int(np.flatnonzero(bad)[0])
            raise AnalysisError(
                f"{folder / (table + '.csv')}: column {c}, run_id {frame['run_id'].iloc[k]}: "
                f"expected a finite number or an empty cell, got {values[k]}"
            )


def _swept_columns(runs) -> list[str]:
    cols = list(runs.columns)
    try:
        start = cols.index("point_id") + 1 if "point_id" in cols else cols.index("seed") + 1
        return cols[start : cols.index("status")]
    except ValueError:
        return []


def _read_table(folder: Path, table: str):
    """:func:`~culture_sim.batch.frames.read_table`, a table that is not one named as such.

    Raises:
        FileNotFoundError: The folder has no such table.
        AnalysisError: The table cannot be read as a table of this tool (garbage, not UTF-8).
    """
    try:
        return read_table(folder, table)
    except FileNotFoundError:
        raise
    except (pd.errors.ParserError, UnicodeDecodeError, ValueError, OSError) as e:
        raise AnalysisError(
            f"{folder}: {table} is not a table written by culture-sim run ({type(e).__name__})"
        ) from None


def _exposure_measures(folder: Path, content):
    """The imitators' measures in their last learning exposure, averaged per run."""
    try:
        ex = _read_table(folder, "exposures")
    except FileNotFoundError:
        return None
    ex = ex[ex["role"] == "imitator"]
    e = learning_exposures(content)
    if e is not None:
        ex = ex[ex["exposure"] < e]  # the generational demonstration exposure is not learning
    if ex.empty:
        return None
    last = ex.groupby(["run_id", "agent"])["exposure"].transform("max")
    ex = ex[ex["exposure"] == last]
    cols = {m: c for m, c in _FROM_EXPOSURES.items() if c in ex and ex[c].notna().any()}
    _check_finite(folder, "exposures", ex, list(cols.values()))
    out = ex.groupby("run_id")[list(cols.values())].mean()
    out.columns = list(cols)
    return out.reset_index() if not out.empty else pd.DataFrame({"run_id": []})


#: The columns of :attr:`Folder.runs` that say which run a row is (the rest are measures).
_RUN_KEYS = ("run_id", "point_id", "replicate", "seed")


def measure_of(name: str) -> Measure:
    """The measure of that name: a known one, else an unbounded ``runs.csv`` column."""
    return MEASURES.get(name) or Measure(name, (-INF, INF), "a runs.csv column")


def available_measures(folder: Folder) -> list[str]:
    """The measures of a folder: the known ones in :data:`MEASURES` order, then the others."""
    cols = [c for c in folder.runs.columns if c not in _RUN_KEYS]
    known = [m for m in MEASURES if m in cols]
    return known + [c for c in cols if c not in MEASURES]


def run_length(folder: Folder):
    """Each run's number of learning exposures (``None`` where the folder does not say)."""
    if "exposures" in folder.points:
        by_point = dict(zip(folder.points["point_id"], folder.points["exposures"], strict=True))
        return folder.runs["point_id"].map(by_point).to_numpy(float)
    e = learning_exposures(folder.content)
    return None if e is None else np.full(len(folder.runs), float(e))


def missing_values(folder: Folder, measures: Sequence[str]) -> list[tuple[str, int, int]]:
    """``(measure, runs without a value, runs)`` of each measure empty in some runs."""
    out = []
    for m in measures:
        k = int(folder.runs[m].isna().sum())
        if 0 < k:
            out.append((m, k, len(folder.runs)))
    return out
