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


def test_float_columns_read_as_the_lists_they_replace():
    # the exposures table keeps its float columns in 9 bytes a value: every read (index,
    # slice, iteration, take, equality, pickling, a DataFrame) must give what the list gave
    import math
    import pickle

    import pandas as pd

    from culture_sim.model.rows import FloatColumn

    values = [0.1 + 0.2, None, -0.0, 1e-300, float("inf"), None, 3.0]
    col = FloatColumn(values[:2])
    col.extend(x for x in values[2:4])
    col.append(values[4])
    col.extend(values[5:])
    assert len(col) == len(values) and col == values and list(col) == values
    assert [col[k] for k in range(len(values))] == values and col[-1] == 3.0
    assert col[1:4] == values[1:4] and col.take([6, 1, 0]) == [3.0, None, values[0]]
    assert all(type(v) is type(w) for v, w in zip(col, values, strict=True))
    assert math.copysign(1, col[2]) == -1  # -0.0 stays -0.0
    assert pickle.loads(pickle.dumps(col)) == values and col != values[:-1]
    nan = FloatColumn([float("nan")])
    assert math.isnan(nan[0]) and nan.take([0]) != [None]
    frame = pd.DataFrame({"x": col, "n": FloatColumn([None] * len(values))})
    want = pd.DataFrame({"x": values, "n": [None] * len(values)})
    pd.testing.assert_frame_equal(frame, want)


def test_a_float_column_extended_from_arrays_holds_what_the_list_would():
    import math

    import numpy as np

    from culture_sim.model.rows import FloatColumn

    x = np.array([0.25, np.nan, -0.0, 7.0, 1e-300])  # 7.0 is marked None
    none = np.array([False, False, False, True, False])
    col = FloatColumn([1.5])
    col.extend_array(x, none)
    got = list(col)
    assert got[0] == 1.5 and got[1] == 0.25 and math.isnan(got[2]) and got[4] is None
    assert math.copysign(1, got[3]) == -1 and got[5] == 1e-300 and len(col) == 6
    assert all(type(v) is float for k, v in enumerate(got) if k != 4)


def test_a_float_column_is_plain_without_reading_its_values():
    """A run's float columns (11 of the exposures table, a value per row) hold Python floats
    and ``None`` by construction: making the run's records does not read them one by one
    to look for numpy scalars."""
    import numpy as np

    from culture_sim.model.rows import FloatColumn
    from culture_sim.scenario.build import plain_column

    class Unread(FloatColumn):
        __slots__ = ()

        def __iter__(self):
            raise AssertionError("read value by value")

    col = Unread([0.5, None])
    assert plain_column(col) is col
    assert plain_column([np.float64(0.5), None]) == [0.5, None]
