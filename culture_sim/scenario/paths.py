"""Dotted paths into a scenario: parsing, checking against the schema, setting in plain data.

A path names one value of a scenario (``alice.looseness``, ``agents[2].lengths.1``,
``graph.params.p``); :func:`check_path` says whether the schema has it, :func:`keys_at` which
keys a mapping of the schema allows (for the "unknown key" messages), :func:`short_names` the
keys of the blocks of settings that stand for a path on their own (``looseness``), and
:func:`set_path` puts a value at a path of plain data. ``--set``, ``sweep:``, ``design:`` and
:class:`~culture_sim.scenario.mesa_model.ScenarioModel` keywords all go through them.

Examples:
    >>> parse_path("agents[2].alice.proposals")
    ['agents', 2, 'alice', 'proposals']
    >>> check_path(["alice", "looseness"]) is None
    True
"""

from __future__ import annotations

import functools
import re
import types
import typing
from typing import Annotated, Any, Union

from pydantic import BaseModel

from .errors import ScenarioError, format_path
from .schema import UNION_TAGS, Scenario

__all__ = [
    "FROZEN_PATHS",
    "LAYOUT_KEYS",
    "parse_path",
    "concrete_types",
    "types_below",
    "types_at",
    "leaf_types",
    "keys_at",
    "expects_mapping",
    "short_names",
    "check_path",
    "set_path",
]

#: Paths a sweep or ``--set`` may not change.
FROZEN_PATHS = {"name", "sweep", "design", "replicates", "seed", "output"}

_PART = re.compile(r"([^.\[\]]+)|\[(-?\d+)\]")


def parse_path(path: str) -> list[str | int]:
    """``agents[2].alice.proposals`` or ``agents.2.alice.proposals`` -> parts.

    Examples:
        >>> parse_path("agents[2].lengths.1")
        ['agents', 2, 'lengths', 1]
        >>> parse_path("sweep.alice.looseness")
        ['sweep', 'alice.looseness']
    """
    if not isinstance(path, str) or not path.strip():
        raise ValueError("a non-empty dotted path such as alice.looseness")
    path = path.strip()
    if path.startswith("sweep."):
        return ["sweep", path[len("sweep.") :]]
    parts: list[str | int] = []
    pos = 0
    while pos < len(path):
        if path[pos] == "." and parts:
            pos += 1
        m = _PART.match(path, pos)
        if not m:
            raise ValueError(f"a dotted path like alice.looseness (problem at character {pos})")
        if m.group(1) is not None:
            tok = m.group(1)
            parts.append(int(tok) if tok.isdigit() else tok)
        else:
            parts.append(int(m.group(2)))
        pos = m.end()
    return parts


def concrete_types(tp) -> list[tuple[Any, tuple]]:
    """The concrete types a (possibly Annotated / Optional / union) type stands for."""
    origin = typing.get_origin(tp)
    if origin is Annotated:
        inner, *meta = typing.get_args(tp)
        tags = tuple(getattr(m, "tag", None) for m in meta if hasattr(m, "tag"))
        return [(t, tags + tg) for t, tg in concrete_types(inner)]
    if origin in (Union, types.UnionType):
        return [x for a in typing.get_args(tp) for x in concrete_types(a)]
    if tp is type(None):
        return []
    return [(tp, ())]


def types_below(tp_list: list, part) -> list:
    """The types the schema allows at ``part`` inside a value of one of ``tp_list``."""
    out = []
    for tp in tp_list:
        for t, tags in concrete_types(tp):
            if isinstance(part, str) and part in UNION_TAGS:
                if part in tags:
                    out.append(t)
                continue
            if t is Any:
                out.append(Any)
            elif isinstance(t, type) and issubclass(t, BaseModel):
                if isinstance(part, str) and part in t.model_fields:
                    out.append(t.model_fields[part].annotation)
            elif typing.get_origin(t) is list and isinstance(part, int):
                out.append(typing.get_args(t)[0])
            elif typing.get_origin(t) is dict and isinstance(part, str):
                out.append(typing.get_args(t)[1])
    return out


def types_at(parts) -> list:
    """The types the schema allows at the path ``parts`` (none if it has no such path)."""
    tps: list = [Scenario]
    for part in parts:
        tps = types_below(tps, part)
    return tps


def leaf_types(parts) -> set:
    """The Python types the schema allows at ``parts`` (``int``, ``float``, ``bool``, ...)."""
    return {t for tp in types_at(parts) for t, _ in concrete_types(tp)}


def keys_at(loc) -> list[str]:
    """The keys the schema allows in the mapping at ``loc`` (for 'unknown key' messages).

    Examples:
        >>> keys_at(["turnover"])
        ['every', 'fraction', 'count', 'who', 'embodiment']
    """
    keys: list[str] = []
    for tp in types_at(loc):
        for t, _ in concrete_types(tp):
            if isinstance(t, type) and issubclass(t, BaseModel):
                keys += [k for k in t.model_fields if k not in keys]
    return keys


def expects_mapping(parts: list) -> bool:
    """Whether the schema wants a mapping at ``parts`` and no string can stand for it there.

    Examples:
        >>> expects_mapping(["turnover"]), expects_mapping(["alice", "correspondence"])
        (True, False)
    """
    kinds = [t for tp in types_at(parts) for t, _ in concrete_types(tp)]
    mapping = [t for t in kinds if isinstance(t, type) and issubclass(t, BaseModel)]
    mapping += [t for t in kinds if typing.get_origin(t) is dict]
    return bool(mapping) and len(mapping) == len(kinds)


#: Top-level mappings that lay out the runs rather than set one run (no short names).
LAYOUT_KEYS = frozenset({"sweep", "design", "inference"})


@functools.cache
def short_names() -> dict[str, tuple[str, ...]]:
    """Each key of a top-level block of settings -> the paths it is short for.

    The blocks are the top-level keys that hold a mapping of settings (``alice``,
    ``transmission``, ``turnover``, ``population``, ``graph``, ``measures``, ``output``, ...;
    not the :data:`LAYOUT_KEYS`). A key that is also a top-level key is left out (it names the
    top-level key); a key of several blocks stands for several paths (it is ambiguous).

    Examples:
        >>> names = short_names()
        >>> names["conformity"], names["every"], names["format"]
        (('transmission.conformity',), ('turnover.every',), ('graph.format', 'output.format'))
    """
    out: dict[str, tuple[str, ...]] = {}
    for block in Scenario.model_fields:
        if block in LAYOUT_KEYS:
            continue
        for key in keys_at([block]):
            if key not in Scenario.model_fields:
                out[key] = (*out.get(key, ()), f"{block}.{key}")
    return dict(sorted(out.items()))


def check_path(parts: list, frozen=frozenset()) -> str | None:
    """``None`` if the schema has the path ``parts`` (not under ``frozen``); else what is wrong."""
    if not parts:
        return "a non-empty path"
    if parts[0] in frozen:
        return f"a path other than {', '.join(sorted(FROZEN_PATHS))} (those are fixed per run)"
    tps: list = [Scenario]
    for k, part in enumerate(parts):
        nxt = types_below(tps, part)
        if not nxt:
            keys = keys_at(parts[:k])
            where = format_path(parts[:k]) or "the scenario"
            if keys:
                return f"an existing scenario path ({where} has: {', '.join(keys)})"
            return f"an existing scenario path ({where} has no key {part!r})"
        tps = nxt
    return None


def set_path(data: dict, parts: list, value) -> None:
    """Set ``value`` at ``parts`` in plain data, creating mappings on the way."""
    cur = data
    for k, part in enumerate(parts):
        last = k == len(parts) - 1
        if isinstance(part, int):
            if not isinstance(cur, list):
                raise ScenarioError(
                    format_path(parts[:k]) or "(top)", "a list to index", type(cur).__name__
                )
            if not -len(cur) <= part < len(cur):
                raise ScenarioError(
                    format_path(parts[: k + 1]),
                    f"an index below {len(cur)} (the list has {len(cur)} items)",
                )
            if last:
                cur[part] = value
            else:
                cur = cur[part]
        else:
            if not isinstance(cur, dict):
                raise ScenarioError(
                    format_path(parts[:k]) or "(top)", "a mapping", type(cur).__name__
                )
            if last:
                cur[part] = value
            else:
                if not isinstance(cur.get(part), dict | list):
                    cur[part] = {}
                cur = cur[part]
