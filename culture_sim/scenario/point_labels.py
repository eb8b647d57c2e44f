"""The labels of sweep and design points, and the short texts of their swept values.

A point is ``{path: value}``; its label names each path whose value differs between the
points (``looseness=0.2; ring``), graphs and generators by their topology, mappings and lists
leaf by leaf, so distinct points get distinct labels. The tables write these texts in the
columns of swept mappings and lists, the figures and reports in their legends.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

__all__ = [
    "point_label",
    "point_labels",
    "point_texts",
    "PointTexts",
    "short_value",
    "GENERATOR_NAMES",
    "LABEL_SEPARATOR",
    "NONE_TEXT",
]


#: Short names of graph generators in labels.
GENERATOR_NAMES = {
    "watts_strogatz_graph": "small-world",
    "newman_watts_strogatz_graph": "small-world",
    "connected_watts_strogatz_graph": "small-world",
    "barabasi_albert_graph": "scale-free",
    "dual_barabasi_albert_graph": "scale-free",
    "extended_barabasi_albert_graph": "scale-free",
    "complete_graph": "complete",
    "cycle_graph": "ring",
}
#: Between the parts of a label (one per swept path).
LABEL_SEPARATOR = "; "
#: The text of a missing value (``None``) in the tables' columns of swept mappings and lists.
NONE_TEXT = "none"


def _canonical(value) -> str:
    """One text per value, for comparing values (mappings with sorted keys)."""
    return json.dumps(value, sort_keys=True, separators=(",", ":"), default=str)


def _number(value, digits: int | None = 3) -> str:
    """``value`` as text, a float to ``digits`` significant digits (``None``: all it needs)."""
    if isinstance(value, float):
        return float.__repr__(value) if digits is None else f"{value:.{digits}g}"
    return str(value)


def short_value(value, digits: int | None = 3, leaves: set | None = None) -> str:
    """A short text for one value (floats to ``digits`` digits, graphs by topology, ...).

    Mappings and lists of no known kind are written leaf by leaf (``node 16, behaviour
    paper.c``), only the ``leaves`` (paths of keys, as :func:`_leaves` names them) if given;
    file paths by their file name.

    Examples:
        >>> short_value({"kind": "generator", "name": "watts_strogatz_graph"})
        'small-world'
        >>> short_value({"action": 1, "state": 1, "effect": 0}), short_value([20, 20, 20])
        ('action+state metric', '20-20-20')
        >>> short_value({"every": 2, "fraction": 0.15, "who": "oldest"})
        'every 2, 15 % oldest'
    """
    if value is None:
        return NONE_TEXT
    if isinstance(value, (bool, int, float)):
        return _number(value, digits)
    if isinstance(value, Mapping):
        text = _mapping_text(value)
        return text if text is not None else _some_leaves(value, digits, leaves)
    if isinstance(value, (list, tuple)):
        if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value):
            return "-".join(_number(v, digits) for v in value)
        return _some_leaves(value, digits, leaves)
    text = str(value)
    return text.replace("\\", "/").rsplit("/", 1)[-1] if "/" in text or "\\" in text else text


def _some_leaves(value, digits: int | None, leaves: set | None) -> str:
    every = _leaves(value)
    some = {at: v for at, v in every.items() if leaves is None or at in leaves}
    return _leaves_text(some or every, digits)


def _mapping_text(value: Mapping) -> str | None:
    """The text of a known kind of mapping (graph, metric, turnover, granularity), else None."""
    keys = set(value)
    if "kind" in value:
        if value["kind"] == "generator":
            return GENERATOR_NAMES.get(value.get("name"), str(value.get("name")))
        if value["kind"] == "file" and value.get("path"):
            return str(value["path"]).replace("\\", "/").rsplit("/", 1)[-1]
        return str(value["kind"])
    if keys and keys <= {"action", "state", "effect"}:
        on = [k for k in ("action", "state", "effect") if float(value.get(k) or 0) > 0]
        return "+".join(on) + " metric"
    if "every" in keys and keys & {"fraction", "count"}:  # turnover
        share = value.get("count")
        if value.get("fraction") is not None:
            share = f"{_number(100 * float(value['fraction']))} %"
        text = f"every {value['every']}, {share} {value.get('who', 'oldest')}"
        return text + (", new embodiment" if value.get("embodiment") == "population" else "")
    if keys and keys <= {"model", "imitator", "match"}:  # alice.granularity
        k = value.get("model", 1)
        k2 = value.get("imitator", k)
        return f"{k}" + (f"/{k2}" if k2 != k else "") + f" {value.get('match', 'path')}"
    return None


def _leaves(value, at: tuple = ()) -> dict[tuple, object]:
    """The scalars inside a mapping or list, by their path of keys and indices."""
    if isinstance(value, Mapping):
        items = value.items()
    elif isinstance(value, (list, tuple)):
        items = enumerate(value)
    else:
        return {at: value}
    out: dict[tuple, object] = {}
    for key, v in items:
        out.update(_leaves(v, (*at, key)))
    return out


def _leaves_text(leaves: Mapping[tuple, object], digits: int | None = 3) -> str:
    """``name value`` of each leaf, named by its last key (not by list indices)."""
    parts = []
    for at, v in leaves.items():
        names = [str(k) for k in at if not isinstance(k, int)]
        text = NONE_TEXT if v is None else _number(v, digits)
        parts.append(f"{names[-1]} {text}" if names else text)
    return ", ".join(parts)


def _self_describing(values: list) -> bool:
    """Whether a path's texts say what they are without its name (graphs, metrics)."""
    texts = [v for v in values if isinstance(v, Mapping)]
    return bool(texts) and all(
        "kind" in v or (set(v) and set(v) <= {"action", "state", "effect"}) for v in texts
    )


def _unique_texts(values: list) -> dict[str, str]:
    """A text for each distinct value of one path (by :func:`_canonical`), distinct texts.

    The short text first (:func:`short_value`, mappings and lists by the leaves in which
    the values differ); floats get digits until they differ; values whose texts still
    collide get the leaves in which they differ, then their full JSON.
    """
    distinct = {_canonical(v): v for v in values}
    differing = _differing_leaves(list(distinct.values())) if len(distinct) > 1 else None
    for digits in _DIGITS:
        texts = {k: short_value(v, digits, differing) for k, v in distinct.items()}
        if len(set(texts.values())) == len(texts):
            return texts
    short = {k: short_value(v, 3, differing) for k, v in distinct.items()}
    crowded = {t for t in short.values() if list(short.values()).count(t) > 1}
    for digits in _DIGITS:
        texts = dict(short)
        for key, value in distinct.items():
            leaves = {at: v for at, v in _leaves(value).items() if at in differing}
            if short[key] in crowded and leaves:
                texts[key] = f"{short[key]} ({_leaves_text(leaves, digits)})"
        if len(set(texts.values())) == len(texts):
            return texts
    return {k: _canonical(v) for k, v in distinct.items()}


#: The significant digits tried for floats in labels, fewest first (``None``: all needed).
_DIGITS = (3, 4, 6, 9, None)


def _differing_leaves(values: list) -> set[tuple]:
    """The leaf paths whose values are not the same in every one of ``values``."""
    leaves = [_leaves(v) for v in values]
    every = {at for lv in leaves for at in lv}
    return {at for at in every if len({_canonical(lv.get(at, NONE_TEXT)) for lv in leaves}) > 1}


@dataclass(frozen=True)
class PointTexts:
    """The labels of a set of points and a short text of each swept value.

    Attributes:
        labels: One label per point, in order: ``name=value`` of each path whose value
            differs between the points, joined by ``"; "`` (``no turnover`` for a missing
            mapping; graphs and metrics by their own name). Distinct points get distinct
            labels; a point identical to an earlier one (a design drawing the same values
            twice) gets its position too (``looseness=0.1 (point 7)``).
        values: Per path, the short text of each distinct value (keyed by its canonical
            JSON): what the tables write in the column of a swept mapping or list.
    """

    labels: list[str]
    values: dict[str, dict[str, str]]

    def text(self, path: str, value) -> str:
        """The short text of ``value`` at ``path`` (``none`` for ``None``)."""
        return self.values[path][_canonical(value)]


def point_texts(points: Sequence[Mapping], ids: Sequence[int] | None = None) -> PointTexts:
    """The :class:`PointTexts` of ``points`` (``{path: value}`` each, in design order).

    ``ids``: the points' ``point_id`` (default their positions), named in the label of a
    point identical to an earlier one.

    Examples:
        >>> t = point_texts([{"turnover": {"every": 2, "fraction": 0.15}, "a.noise": 0.1},
        ...                  {"turnover": None, "a.noise": 0.1}])
        >>> t.labels
        ['turnover=every 2, 15 % oldest', 'no turnover']
        >>> t.text("turnover", None)
        'none'
    """
    points = [dict(p) for p in points]
    paths = list(dict.fromkeys(path for p in points for path in p))
    values = {path: _unique_texts([p.get(path) for p in points]) for path in paths}
    shown = [path for path in paths if len(values[path]) > 1] or paths
    leaves = [str(path).rsplit(".", 1)[-1] for path in shown]
    names = {
        path: leaf if leaves.count(leaf) == 1 else str(path)
        for path, leaf in zip(shown, leaves, strict=True)
    }
    bare = {path for path in shown if _self_describing([p.get(path) for p in points])}

    def part(path: str, value) -> str:
        text = values[path][_canonical(value)]
        if value is None and path not in bare and len(values[path]) > 1:
            return f"no {names[path]}"
        return text if path in bare else f"{names[path]}={text}"

    labels = [
        LABEL_SEPARATOR.join(part(path, p.get(path)) for path in shown) or "all runs"
        for p in points
    ]
    return PointTexts(_told_apart(labels, ids or range(len(labels))), values)


def _told_apart(labels: list[str], ids: Sequence[int]) -> list[str]:
    """The labels, those of identical points after the first told apart: ``x=1 (point 7)``."""
    seen: set[str] = set()
    out = []
    for k, label in zip(ids, labels, strict=True):
        out.append(label if label not in seen else f"{label} (point {k})")
        seen.add(label)
    return out


def point_labels(points: Sequence[Mapping]) -> list[str]:
    """The labels of ``points`` (:attr:`PointTexts.labels`).

    Examples:
        >>> point_labels([{"alice.looseness": 0.123456, "graph": {"kind": "ring"}},
        ...               {"alice.looseness": 0.2, "graph": {"kind": "ring"}}])
        ['looseness=0.123', 'looseness=0.2']
        >>> point_labels([{}])
        ['all runs']
    """
    return point_texts(points).labels


def point_label(point: Mapping) -> str:
    """The label of one point on its own (:func:`point_labels` of ``[point]``: every path).

    Examples:
        >>> point_label({"alice.looseness": 0.123456, "graph": {"kind": "ring"}})
        'looseness=0.123; ring'
    """
    return point_labels([point])[0]
