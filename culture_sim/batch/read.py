"""Reading a results folder with one documented type per column (docs/results.md).

:func:`read_results` gives every table of a results folder, CSV or Parquet alike, as pandas
DataFrames whose columns have the types of :data:`COLUMN_TYPES`: ids and labels as
``string`` (an agent ``0`` stays the text ``"0"``), counts and exposures as ``Int64``, flags
as ``boolean`` (both nullable: a missing value is ``pd.NA``, not a float NaN) and measures as
``float64`` (NaN where a measure does not apply). The swept columns get the type of their
values in ``points.csv`` (:func:`swept_types`). A column the table of types does not list is
read with pandas' defaults, so new tables and columns read without a change here; adding a
line to :data:`COLUMN_TYPES` gives one its documented type.

Examples:
    >>> import culture_sim
    >>> results = culture_sim.read_results("reports/sweep-looseness")  # doctest: +SKIP
    >>> results.exposures["acquired"].dtype, results.paths["runs"].name  # doctest: +SKIP
    (BooleanDtype, 'runs.csv')
"""

from __future__ import annotations

import csv
import json
import os
from collections.abc import Iterator, Mapping
from pathlib import Path

import pandas as pd

__all__ = [
    "COLUMN_TYPES",
    "ResultTables",
    "read_results",
    "points_cells",
    "read_typed",
    "swept_types",
    "typed",
]

_ID = {"run_id": "Int64", "replicate": "Int64", "seed": "Int64", "point_id": "Int64"}
_EXPOSURES = {
    "agent": "string",
    "generation": "Int64",
    "model": "string",
    "role": "string",
    "n_joints": "Int64",
    "lengths": "string",
    "exposure": "Int64",
    "error": "float64",
    "error_action": "float64",
    "error_state": "float64",
    "error_effect": "float64",
    "library_keys": "Int64",
    "library_actions": "Int64",
    "distinct_actions": "Int64",
    "trace_distance_to_model": "float64",
    "shape_disparity_to_model": "float64",
    "action_identity_to_model": "float64",
    "trace_distance_to_origin": "float64",
    "shape_disparity_to_origin": "float64",
    "action_identity_to_origin": "float64",
    "action_edit_distance_to_origin": "float64",
    "distance": "Int64",
    "tradition": "string",
    "acquired": "boolean",
    "birth": "Int64",
    "age": "Int64",
    "majority_share": "float64",
    "phase_identity_to_origin": "float64",
}
_RUNS = {
    "status": "string",
    "message": "string",
    "wall_s": "float64",
    "n_agents": "Int64",
    "n_edges": "Int64",
    "converged_tick": "Int64",
    "traditions": "Int64",
    "diversity_shannon": "float64",
    "diversity_simpson": "float64",
    "consensus": "float64",
    "tradition_survival": "Int64",
    "stable_tick": "Int64",
    "consensus_tick": "Int64",
    "spread_share": "float64",
    "t50": "Int64",
    "t50_acquired": "Int64",
    "spread_radius": "Int64",
    "acquisition_distance_rho": "float64",
}
_TICKS = {
    "tick": "Int64",
    "action": "string",
    "state": "string",
    "tip_x": "float64",
    "tip_y": "float64",
}
_DIFFUSION = {
    "adopters": "Int64",
    "reachable": "Int64",
    "share": "float64",
    "group": "string",
    "count": "Int64",
    "acquired_share": "float64",
    "model_tradition": "string",
    "same_class": "boolean",
    "first_exposure": "Int64",
    "source": "string",
    "source_distance": "Int64",
    "path_length": "Int64",
    "seeded": "boolean",
    "peak_share": "float64",
    "final_share": "float64",
}
_POINTS = {"label": "string"}
#: The pandas type of every column the results tables write, by column name (a name means
#: the same in every table). Extend it with a new table's columns.
COLUMN_TYPES: dict[str, str] = {
    **_ID,
    **_EXPOSURES,
    **_RUNS,
    **_TICKS,
    **_DIFFUSION,
    **_POINTS,
}
_TEXTS_OF_POINTS = "string"


def _scalar_kind(text: str):
    """The kind of one cell of points.csv: None, bool, int, float, 'mapping' or str."""
    if text == "":
        return None
    if text in ("True", "False"):
        return bool
    for kind in (int, float):
        try:
            kind(text)
            return kind
        except ValueError:
            pass
    if text[0] in "{[":
        try:
            json.loads(text)
            return "mapping"
        except ValueError:
            pass
    return str


def swept_types(points: Mapping[str, list]) -> dict[str, str]:
    """The type of each swept column, from its cells in points.csv (``{column: [text]}``).

    Numbers: ``Int64`` when every value is an integer, else ``float64``; ``boolean`` for
    ``True``/``False``; ``string`` for text and for mappings and lists (points.csv holds
    them as JSON, the other tables as their short text).

    Examples:
        >>> swept_types({"a.x": ["0.0", "0.1"], "a.n": ["1", ""], "t": ['{"every": 2}', ""]})
        {'a.x': 'float64', 'a.n': 'Int64', 't': 'string'}
    """
    out = {}
    for column, cells in points.items():
        kinds = {_scalar_kind(str(c)) for c in cells} - {None}
        if kinds == {bool}:
            out[column] = "boolean"
        elif kinds == {int}:
            out[column] = "Int64"
        elif kinds and kinds <= {int, float}:
            out[column] = "float64"
        else:
            out[column] = _TEXTS_OF_POINTS
    return out


def points_cells(folder: Path) -> dict[str, list]:
    """The parameter columns of a folder's points table as text (empty: no points table)."""
    f = folder / "points.csv"
    if f.is_file():
        with open(f, newline="") as fh:
            rows = list(csv.reader(fh))
        head = rows[0] if rows else []
        return {c: [r[k] for r in rows[1:]] for k, c in enumerate(head) if c not in COLUMN_TYPES}
    f = folder / "points.parquet"
    if f.is_file():
        frame = pd.read_parquet(f)
        return {
            c: ["" if pd.isna(v) else str(v) for v in frame[c]]
            for c in frame.columns
            if c not in COLUMN_TYPES
        }
    return {}


def _types(columns, swept: Mapping[str, str]) -> dict[str, str]:
    return {c: COLUMN_TYPES.get(c) or swept[c] for c in columns if c in COLUMN_TYPES or c in swept}


def typed(frame, swept: Mapping[str, str] | None = None):
    """``frame`` with the documented type of each column it has (others as they are)."""
    types = _types(frame.columns, swept or {})
    return frame.astype({c: t for c, t in types.items() if str(frame[c].dtype) != t})


def read_typed(path: str | os.PathLike, swept: Mapping[str, str] | None = None):
    """One table's file (``.csv`` or ``.parquet``) as a DataFrame of the documented types.

    Args:
        path: The file.
        swept: The types of the swept columns (:func:`swept_types`), if known.
    """
    path = Path(path)
    if path.suffix == ".parquet":
        return typed(pd.read_parquet(path), swept)
    with open(path, newline="") as fh:
        header = next(csv.reader([fh.readline()]), [])
    return pd.read_csv(path, dtype=_types(header, swept or {}), keep_default_na=True)


class ResultTables(Mapping):
    """The tables of a results folder by name, each read (and typed) when first asked for.

    ``tables["exposures"]`` or ``tables.exposures`` is the DataFrame; :attr:`paths` gives the
    files, for those who read them themselves.

    Attributes:
        folder: The results folder.
        paths: Table name -> its file (``exposures`` -> ``.../exposures.csv``).
        swept: The type of each swept column (:func:`swept_types`).
    """

    def __init__(self, folder: str | os.PathLike):
        self.folder = Path(folder)
        if not self.folder.is_dir():
            raise FileNotFoundError(f"{self.folder} is not a results folder (no such folder)")
        self.paths: dict[str, Path] = {}
        for f in sorted(self.folder.iterdir()):
            if f.is_file() and f.suffix in (".csv", ".parquet") and not f.name.startswith("."):
                self.paths.setdefault(f.stem, f)
        if not self.paths:
            raise FileNotFoundError(f"{self.folder} has no tables (.csv or .parquet files)")
        self.swept = swept_types(points_cells(self.folder))
        self._frames: dict = {}

    def __getitem__(self, name: str):
        if name not in self.paths:
            raise KeyError(f"{self.folder} has no table {name!r} (it has {', '.join(self)})")
        if name not in self._frames:
            self._frames[name] = read_typed(self.paths[name], self.swept)
        return self._frames[name]

    def __getattr__(self, name: str):
        if name.startswith("_") or name not in self.__dict__.get("paths", {}):
            raise AttributeError(name)
        return self[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self.paths)

    def __len__(self) -> int:
        return len(self.paths)

    def __repr__(self) -> str:
        return f"ResultTables({str(self.folder)!r}: {', '.join(self)})"


def read_results(folder: str | os.PathLike) -> ResultTables:
    """Every table of a results folder (CSV or Parquet) as DataFrames of the documented types.

    The tables are read when first asked for (a large ``exposures`` table is not read to get
    ``runs``). Column types: :data:`COLUMN_TYPES` and docs/results.md.

    Args:
        folder: The results folder (``culture-sim run --out``).

    Returns:
        A :class:`ResultTables`: ``results["runs"]`` (or ``results.runs``) is the DataFrame,
        ``results.paths["runs"]`` its file.

    Raises:
        FileNotFoundError: The folder does not exist or holds no table.
    """
    return ResultTables(folder)
