"""A table of rows kept as its columns (the exposures table of a run).

A population's run has one row per agent x exposure: 300,000 rows of 27 values at 100,000
arms. A dict per row costs about a kilobyte more per row than the columns it is read from, so
the rows are kept as columns, and a row is made (as a dict) only when one is read. Code that
can work a column at a time (the CSV writer) reads :attr:`ColumnRows.columns` instead.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence

__all__ = ["ColumnRows"]


class ColumnRows(Sequence):
    """Rows read from columns of equal length: each row is a dict, keys in column order.

    Args:
        columns: ``{name: values}``, one list per column (not copied).

    Examples:
        >>> rows = ColumnRows({"agent": ["a", "b"], "exposure": [0, 0]})
        >>> len(rows), rows[1], rows == [{"agent": "a", "exposure": 0}, rows[1]]
        (2, {'agent': 'b', 'exposure': 0}, True)
    """

    __slots__ = ("columns",)

    def __init__(self, columns: Mapping[str, list]):
        sizes = {len(v) for v in columns.values()}
        if len(sizes) > 1:
            raise ValueError(f"columns of different lengths: {sorted(sizes)}")
        self.columns = dict(columns)

    def __len__(self) -> int:
        return len(next(iter(self.columns.values()), ()))

    def __getitem__(self, k):
        if isinstance(k, slice):
            return [self[i] for i in range(*k.indices(len(self)))]
        n = len(self)
        if k < 0:
            k += n
        if not 0 <= k < n:
            raise IndexError("row index out of range")
        return {c: v[k] for c, v in self.columns.items()}

    def __iter__(self) -> Iterator[dict]:
        names = list(self.columns)
        return (
            dict(zip(names, vals, strict=True)) for vals in zip(*self.columns.values(), strict=True)
        )

    def __eq__(self, other) -> bool:
        if isinstance(other, ColumnRows):
            return list(self.columns) == list(other.columns) and self.columns == other.columns
        if isinstance(other, Sequence) and not isinstance(other, str):
            return len(self) == len(other) and all(a == b for a, b in zip(self, other, strict=True))
        return NotImplemented

    __hash__ = None  # mutable, like a list

    def __repr__(self) -> str:
        return f"ColumnRows({len(self)} rows: {', '.join(self.columns)})"
