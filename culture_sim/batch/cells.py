"""The text of CSV cells and lines: the same bytes on every machine and executor.

Cells are formatted by :func:`cell`: floats with ``repr`` (the shortest text that reads back
to the same double), so the bytes depend on the values only, not on the executor.
:func:`csv_lines` builds many lines a column at a time, with the same text as one
:func:`csv_line` per row. Agents sort by :func:`natural_key`: digit runs compare as numbers,
so ``imitator2`` comes before ``imitator10`` and numeric ids sort numerically.
"""

from __future__ import annotations

import csv
import io
import json
import re
from collections.abc import Iterable, Mapping

__all__ = ["cell", "csv_line", "csv_lines", "natural_key"]


def cell(value) -> str:
    r"""The CSV text of one value, the same bytes on every machine and executor.

    ``None`` is empty; floats use ``repr`` (shortest round-trip text, ``nan``, ``inf``);
    integers and numpy scalars print as Python numbers; sequences join with ``|`` (as in
    ``20|20|20``); mappings become sorted JSON; line breaks in text become spaces, so that one
    record is always one line.

    Examples:
        >>> [cell(v) for v in (None, 0.1, 2, True, (20, 20.5), "a\nb")]
        ['', '0.1', '2', 'True', '20|20.5', 'a b']
    """
    if value is None:
        return ""
    if isinstance(value, str):
        return value.replace("\r\n", " ").replace("\n", " ").replace("\r", " ")
    if isinstance(value, bool):
        return str(value)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):  # also numpy.float64, whose own repr is "np.float64(...)"
        return float.__repr__(float(value))
    if isinstance(value, Mapping):
        return cell(json.dumps(value, sort_keys=True, default=str))
    if isinstance(value, (list, tuple)):
        return "|".join(cell(v) for v in value)
    # numpy scalars and arrays, without importing numpy here
    if hasattr(value, "dtype") and hasattr(value, "tolist"):
        return cell(value.tolist())
    return cell(str(value))


def csv_line(values: Iterable) -> str:
    """One CSV line of the :func:`cell` texts of ``values``, ending with a line break."""
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerow([cell(v) for v in values])
    return buf.getvalue()


def _quoted(text: str) -> str:
    """``text`` as the csv module writes one field (minimal quoting)."""
    if "," in text or '"' in text or "\n" in text or "\r" in text:
        return '"' + text.replace('"', '""') + '"'
    return text


#: :func:`cell` of values of these exact types, without its chain of checks
_CELL_OF_TYPE = {
    type(None): lambda v: "",
    int: int.__repr__,
    bool: str,
    float: float.__repr__,
}


def _float_fields(values: list) -> list[str]:
    """:func:`cell` of floats and ``None``, each distinct value made text once.

    ``repr`` of a float costs about ten times a dict lookup, and a run's columns repeat
    their values (tips of the same poses, errors of the same actions).
    """
    text = dict.fromkeys(values)
    for v in text:
        text[v] = "" if v is None else float.__repr__(v)
    fields = list(map(text.__getitem__, values))
    if 0.0 in text:  # 0.0 and -0.0 are one key, but their texts differ
        fields = [float.__repr__(v) if v == 0 else f for v, f in zip(values, fields, strict=True)]
    return fields


def _column(values: list) -> list[str]:
    """The CSV fields of one column: :func:`cell` of each value, quoted as in :func:`csv_line`."""
    kinds = set(map(type, values))
    if float in kinds and kinds <= {float, type(None)}:  # (1 == 1.0 == True: not with those)
        return _float_fields(values)
    if kinds <= _CELL_OF_TYPE.keys():  # numbers and None: nothing to quote
        if len(kinds) == 1:
            return list(map(_CELL_OF_TYPE[kinds.pop()], values))
        return [_CELL_OF_TYPE[type(v)](v) for v in values]
    if kinds == {str}:  # text: cell() only replaces line breaks, and there are rarely any
        joined = "\x00".join(values)
        texts = values if "\n" not in joined and "\r" not in joined else [cell(v) for v in values]
    else:
        texts = [cell(v) for v in values]
    joined = "\x00".join(texts)
    if "," in joined or '"' in joined or "\n" in joined or "\r" in joined:
        return [_quoted(t) for t in texts]
    return texts


def csv_lines(prefix: list, columns: list[list]) -> str:
    """CSV lines of ``prefix`` (the same in every line) followed by ``columns`` of values.

    The same text as one :func:`csv_line` per row, built a column at a time.
    """
    if not columns or not columns[0]:
        return ""
    if not prefix and len(columns) == 1:  # a lone empty field is written as ""
        return "".join(csv_line([v]) for v in columns[0])
    head = "".join(_quoted(cell(v)) + "," for v in prefix)
    fields = [_column(values) for values in columns]
    return "".join(head + ",".join(row) + "\n" for row in zip(*fields, strict=True))


_DIGITS = re.compile(r"(\d+)")


def natural_key(text) -> tuple:
    """Sort key comparing digit runs as numbers: ``a2 < a10``; ties broken by the raw text."""
    s = str(text)
    parts = _DIGITS.split(s)
    return tuple(int(p) if i % 2 else p for i, p in enumerate(parts)) + (s,)
