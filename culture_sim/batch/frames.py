"""The tables of a results folder as pandas DataFrames, and their Parquet copies.

:func:`read_table` reads one table, from Parquet or CSV alike, with pandas' own inference
(ids and texts of :data:`TEXT_COLUMNS` as text); :func:`write_parquet` replaces the CSV
tables of a finished sweep by Parquet files with the documented column types
(:func:`culture_sim.batch.read.read_typed`).
"""

from __future__ import annotations

import csv
import io
import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from .cells import cell
from .errors import BatchError
from .read import points_cells, read_typed, swept_types
from .safe_io import write_atomic

__all__ = ["TEXT_COLUMNS", "read_table", "write_parquet"]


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
        import pyarrow  # noqa: F401 - an optional extra; pandas writes Parquet through it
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
