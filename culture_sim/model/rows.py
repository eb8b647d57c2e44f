"""A table of rows kept as its columns (the exposures table of a run).

A population's run has one row per agent x exposure: 300,000 rows of 27 values at 100,000
arms. A dict per row costs about a kilobyte more per row than the columns it is read from, so
the rows are kept as columns, and a row is made (as a dict) only when one is read. Code that
can work a column at a time (the CSV writer) reads :attr:`ColumnRows.columns` instead.
"""

from __future__ import annotations

from array import array
from collections.abc import Iterable, Iterator, Mapping, Sequence

import numpy as np

__all__ = ["ColumnRows", "FloatColumn"]


class FloatColumn(Sequence):
    """A column of floats and ``None`` stored as 9 bytes a value (a list takes 32).

    Reads give Python ``float`` (or ``None``) like the list it stands for; ``append`` and
    ``extend`` add to it as Mesa's DataCollector and the model do. Every float is kept as it
    is, NaN and ``-0.0`` included (``None`` is marked apart).

    Examples:
        >>> c = FloatColumn([0.5, None])
        >>> c.append(-0.0)
        >>> list(c), c == [0.5, None, -0.0], c.take([2, 0])
        ([0.5, None, -0.0], True, [-0.0, 0.5])
    """

    __slots__ = ("_values", "_none")

    def __init__(self, values: Iterable = ()):
        self._values = array("d")
        self._none = bytearray()
        self.extend(values)

    def append(self, value) -> None:
        """Add one value (a float or ``None``)."""
        self._none.append(value is None)
        self._values.append(0.0 if value is None else value)

    def extend(self, values: Iterable) -> None:
        """Add values (floats or ``None``)."""
        values = values if isinstance(values, list | tuple) else list(values)
        self._none.extend(v is None for v in values)
        self._values.extend(0.0 if v is None else v for v in values)

    def extend_array(self, values, none) -> None:
        """Add the floats of a numpy array, ``None`` where the boolean array ``none`` is set.

        The same column as :meth:`extend` with the list of those values, without a Python
        object per value.
        """
        self._none.extend(none.astype(np.uint8).tobytes())
        self._values.frombytes(np.where(none, 0.0, values).astype(np.float64).tobytes())

    def __len__(self) -> int:
        return len(self._values)

    def __getitem__(self, k):
        if isinstance(k, slice):
            return self.take(range(*k.indices(len(self))))
        return None if self._none[k] else self._values[k]

    def __iter__(self) -> Iterator:
        return (None if m else v for v, m in zip(self._values, self._none, strict=True))

    def take(self, rows: Iterable[int]) -> list:
        """The values at ``rows``, as a list."""
        values, none = self._values, self._none
        return [None if none[k] else values[k] for k in rows]

    def __eq__(self, other) -> bool:
        if isinstance(other, Sequence) and not isinstance(other, str):
            return len(self) == len(other) and all(a == b for a, b in zip(self, other, strict=True))
        return NotImplemented

    __hash__ = None  # mutable, like a list

    def __repr__(self) -> str:
        return f"FloatColumn({list(self)!r})"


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
