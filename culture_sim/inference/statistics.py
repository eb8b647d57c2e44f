"""The summary statistics an inference compares: observed ones, and those of simulated runs.

A statistic is a ``runs.csv`` measure (one number per run, e.g. ``majority_share``) or a
curve, ``{curve: diffusion.share, tradition: m}``: the tradition's column of ``diffusion.csv``
at each exposure (one number per exposure). Both sides are means over runs: the observed
statistics are the means over the ``ok`` runs of the observed results folder (or over the rows
of an observed CSV, which may hold a single row), and a particle's are the means over its
``replicates`` runs. Statistics are flat ``{id: float}`` mappings; a measure's id is its name,
a curve's ids are ``diffusion.share[m]@e`` for each exposure ``e``.

Examples:
    >>> stats = Statistics(["consensus"], exposures=3)
    >>> stats.ids
    ['consensus']
    >>> stats.of_runs([{"run": {"consensus": 0.5}, "diffusion": []},
    ...                {"run": {"consensus": 1.0}, "diffusion": []}])
    {'consensus': 0.75}
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from ..batch.frames import read_table
from ..scenario.build import RUN_FIELDS
from ..scenario.errors import ScenarioError, format_path

__all__ = ["Statistics", "curve_id", "read_observed", "check_statistics"]

#: Measures of runs.csv that are counts of the setting, not outcomes: never statistics.
_SETTINGS = ("n_agents", "n_edges")


def curve_id(curve: str, tradition, exposure: int) -> str:
    """The id of one point of a curve statistic.

    Examples:
        >>> curve_id("diffusion.share", "m", 4)
        'diffusion.share[m]@4'
    """
    return f"{curve}[{tradition}]@{int(exposure)}"


def _field(k: int, *rest) -> str:
    return format_path(("inference", "statistics", k, *rest))


def check_statistics(statistics: Sequence) -> None:
    """Each statistic names a ``runs.csv`` measure (or is a curve).

    Raises:
        ScenarioError: Naming ``inference.statistics[k]``.
    """
    measures = [m for m in RUN_FIELDS if m not in _SETTINGS]
    for k, s in enumerate(statistics):
        if isinstance(s, str) and s not in measures:
            raise ScenarioError(
                _field(k), f"a runs.csv measure (one of {', '.join(measures)})", repr(s)
            )


class Statistics:
    """The statistics of an ``inference:`` block, and how to compute them from runs.

    Args:
        statistics: The block's ``statistics`` (names, or curve blocks with ``curve`` and
            ``tradition``).
        exposures: The scenario's exposures (the length of every curve).
    """

    def __init__(self, statistics: Sequence, exposures: int):
        self.measures = [s for s in statistics if isinstance(s, str)]
        self.curves = [
            (s.curve.split(".", 1)[1], str(s.tradition), s.curve)
            for s in statistics
            if not isinstance(s, str)
        ]
        self.exposures = int(exposures)

    @property
    def ids(self) -> list[str]:
        """Every statistic's id, in order (measures, then each curve's exposures)."""
        ids = list(self.measures)
        for _, tradition, name in self.curves:
            ids += [curve_id(name, tradition, e) for e in range(self.exposures)]
        return ids

    def of_runs(self, runs: Sequence[dict]) -> dict[str, float]:
        """The means over ``runs`` (each ``{"run": runs.csv fields, "diffusion": rows}``).

        A measure a run left empty (``None``) makes the mean NaN (such a particle is never
        accepted).
        """
        out = {}
        for m in self.measures:
            values = [r["run"].get(m) for r in runs]
            out[m] = float(np.mean([np.nan if v is None else float(v) for v in values]))
        for column, tradition, name in self.curves:
            sums = np.zeros(self.exposures)
            for r in runs:
                sums += _curve(r["diffusion"], column, tradition, self.exposures)
            for e, value in enumerate(sums / max(len(runs), 1)):
                out[curve_id(name, tradition, e)] = float(value)
        return out


def _curve(rows, column: str, tradition: str, exposures: int) -> np.ndarray:
    """One run's curve: ``column`` of the tradition's rows by exposure (0 where it has none)."""
    values = np.zeros(exposures)
    for row in rows:
        if str(row["tradition"]) == tradition and 0 <= int(row["exposure"]) < exposures:
            values[int(row["exposure"])] = float(row[column])
    return values


# --- observed ---------------------------------------------------------------------------------
def _observed_path(observed: str, base: Path | None) -> Path:
    path = Path(observed)
    if not path.is_absolute() and base is not None:
        path = base / path
    return path


def read_observed(block, exposures: int, base: Path | None = None) -> tuple[dict[str, float], int]:
    """The observed statistics of an ``inference:`` block (means over the observed runs).

    Args:
        block: The :class:`~culture_sim.scenario.schema.InferenceBlock`.
        exposures: The scenario's exposures (the length of every curve).
        base: The folder a relative ``observed`` path is read from (the scenario file's).

    Returns:
        The statistics (``{id: mean}``) and the number of observed runs (rows) averaged.

    Raises:
        ScenarioError: A missing folder or file, a statistic that is not a column of the
            observed data, a tradition or exposure it lacks, an empty (NaN) value.
    """
    path = _observed_path(block.observed, base)
    stats = Statistics(block.statistics, exposures)
    runs, source = _observed_runs(path)
    for k, s in enumerate(block.statistics):
        if isinstance(s, str):
            _check_column(runs, s, k, source)
    curves = {}
    if stats.curves:
        curves = _observed_curves(path, runs, block.statistics, exposures)
    ids = runs["run_id"].tolist() if "run_id" in runs.columns else [None] * len(runs)
    records = [
        {
            "run": {m: float(v) for m, v in zip(stats.measures, values, strict=True)},
            "diffusion": curves.get(run_id, []),
        }
        for run_id, values in zip(ids, runs[stats.measures].itertuples(index=False), strict=True)
    ]
    return stats.of_runs(records), len(records)


def _observed_runs(path: Path) -> tuple[pd.DataFrame, str]:
    """The observed rows (a results folder's ok runs, or a CSV file's rows) and their file."""
    where = "inference.observed"
    if path.is_dir():
        try:
            runs = read_table(path, "runs")
        except (FileNotFoundError, ValueError, pd.errors.ParserError) as e:
            raise ScenarioError(where, f"a results folder with a readable runs.csv ({e})") from None
        if "status" in runs.columns:
            runs = runs[runs["status"] == "ok"]
        source = f"{path}/runs.csv"
    elif path.is_file():
        try:
            runs = pd.read_csv(path)
        except (ValueError, pd.errors.ParserError, UnicodeDecodeError) as e:
            raise ScenarioError(where, f"a readable CSV file ({e})", str(path)) from None
        source = str(path)
    else:
        raise ScenarioError(where, "an existing results folder or CSV file", str(path))
    if runs.empty:
        raise ScenarioError(where, f"at least one (ok) row in {source}", "none")
    return runs, source


def _check_column(runs, s: str, k: int, source: str) -> None:
    """``s`` is a column of numbers of the observed ``runs``."""
    if s not in runs.columns:
        raise ScenarioError(_field(k), f"a column of the observed data {source}", repr(s))
    values = pd.to_numeric(runs[s], errors="coerce")
    if values.isna().any():
        row = int(np.flatnonzero(values.isna().to_numpy())[0])
        raise ScenarioError(
            _field(k),
            f"a number in every row of its column of {source} (the statistics are means "
            "over the rows)",
            f"an empty or non-numeric value in data row {row + 1}",
        )
    runs[s] = values


def _observed_curves(path: Path, runs, statistics, exposures: int) -> dict:
    """``{run_id: diffusion rows}`` of the observed runs, each curve statistic checked."""
    k, s = next((k, s) for k, s in enumerate(statistics) if not isinstance(s, str))
    if not path.is_dir():
        raise ScenarioError(
            _field(k),
            "a results folder as inference.observed (a curve is read from its diffusion.csv)",
            f"the file {path}",
        )
    source = f"{path}/diffusion.csv"
    try:
        rows = read_table(path, "diffusion")
    except (FileNotFoundError, ValueError, pd.errors.ParserError) as e:
        raise ScenarioError(_field(k), f"an observed folder with diffusion.csv ({e})") from None
    rows = rows[rows["run_id"].isin(runs["run_id"])]
    rows["tradition"] = rows["tradition"].astype(str)
    labels = sorted(rows["tradition"].unique())
    for k, s in enumerate(statistics):
        if isinstance(s, str):
            continue
        column = s.curve.split(".", 1)[1]
        mine = rows[rows["tradition"] == str(s.tradition)]
        if mine.empty:
            raise ScenarioError(
                _field(k, "tradition"),
                f"a tradition of {source} (it has: {', '.join(labels) or 'none'})",
                repr(s.tradition),
            )
        if pd.to_numeric(mine[column], errors="coerce").isna().any():
            raise ScenarioError(
                _field(k),
                f"a number in every {column} cell of tradition {s.tradition} in {source}",
                "an empty or non-numeric value",
            )
        last = int(mine["exposure"].max())
        if last != exposures - 1:
            raise ScenarioError(
                _field(k),
                f"observed exposures 0..{exposures - 1} in {source} (the scenario's exposures)",
                f"exposures up to {last}",
            )
    return {run_id: group.to_dict("records") for run_id, group in rows.groupby("run_id")}
