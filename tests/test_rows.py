"""ColumnRows: a run's exposures rows read from its columns."""

from __future__ import annotations

import pytest

from culture_sim.model.rows import ColumnRows


def test_column_rows_read_as_the_list_of_dicts_they_hold():
    cols = {"agent": ["a", "b", "c"], "exposure": [0, 1, 2], "error": [None, 0.5, 1.0]}
    dicts = [dict(zip(cols, vals, strict=True)) for vals in zip(*cols.values(), strict=True)]
    rows = ColumnRows(cols)
    assert len(rows) == 3 and list(rows) == dicts and rows == dicts
    assert [rows[k] for k in (0, 1, 2, -1)] == [*dicts, dicts[-1]]
    assert rows[1:] == dicts[1:] and list(rows[1]) == ["agent", "exposure", "error"]
    assert rows != dicts[:2] and rows != [*dicts[:2], {**dicts[2], "error": 2.0}]
    assert rows == ColumnRows(dict(cols)) and len(ColumnRows({})) == 0
    with pytest.raises(IndexError):
        rows[3]


def test_column_rows_refuse_columns_of_different_lengths():
    with pytest.raises(ValueError, match="different lengths"):
        ColumnRows({"a": [1, 2], "b": [1]})
