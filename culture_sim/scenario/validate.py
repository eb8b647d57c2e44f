"""Validation of plain data against the schema, with messages naming each field's path.

:func:`validate_data` turns pydantic's errors into a :class:`ScenarioError` per problem: the
field's dotted path (without pydantic's union tags), what was expected ("unknown key 'x';
expected one of: ..." names the keys the schema allows there) and what was found.

Examples:
    >>> validate_data({"name": "x", "agents": [{"id": "a", "lengths": [1]}], "seed": -1})
    Traceback (most recent call last):
    ...
    culture_sim.scenario.errors.ScenarioError: seed: expected greater than or equal to 0, got -1
"""

from __future__ import annotations

from typing import Any

from pydantic import ValidationError

from .errors import ScenarioError, format_path
from .paths import keys_at
from .schema import UNION_TAGS, Scenario

__all__ = ["validate_data"]


def _expected(err: dict) -> tuple[str, str | None]:
    kind, msg = err["type"], err["msg"]
    if kind == "extra_forbidden":
        keys = keys_at(err["loc"][:-1])
        return (
            f"unknown key {err['loc'][-1]!r}; expected one of: {', '.join(keys)}"
            if keys
            else f"unknown key {err['loc'][-1]!r}"
        ), None
    if kind == "missing":
        return "this key (it is required)", None
    text = msg
    for prefix in ("Input should be ", "Value error, ", "Assertion failed, "):
        if text.startswith(prefix):
            text = text[len(prefix) :]
    if msg.startswith("Input should have"):
        text = "a value that has" + msg[len("Input should have") :]
    elif msg.startswith("String should"):
        text = "a string that should" + msg[len("String should") :]
    elif msg.startswith("List should"):
        text = "a list that should" + msg[len("List should") :]
    elif msg.startswith("Value should"):
        text = "a value that should" + msg[len("Value should") :]
    text = text.replace(" after validation", "").replace("should have", "has")
    text = text.replace("should match", "matches").replace("should be", "is")
    got = err.get("input")
    got_text = None
    if not isinstance(got, dict | list) or kind.endswith("_type"):
        got_text = repr(got) if len(repr(got)) <= 80 else repr(got)[:77] + "..."
        if isinstance(got, dict):
            got_text = "a mapping"
        elif isinstance(got, list):
            got_text = "a list"
    return text, got_text


def validate_data(data: Any, file: str | None = None) -> Scenario:
    """Validate plain data against the schema; raise :class:`ScenarioError` on problems."""
    if not isinstance(data, dict):
        what = "an empty file" if data is None else f"a {type(data).__name__}"
        raise ScenarioError(
            "", "a YAML mapping of scenario keys (name, agents, graph, ...)", what, file=file
        )
    bad = [k for k in data if not isinstance(k, str)]
    if bad:
        raise ScenarioError("", "string keys", repr(bad[0]), file=file)
    try:
        return Scenario.model_validate(data)
    except ValidationError as e:
        problems = []
        for err in e.errors()[:8]:
            loc = tuple(p for p in err["loc"] if p not in UNION_TAGS)
            expected, got = _expected(err)
            problems.append((format_path(loc), expected, got))
        p0 = problems[0]
        raise ScenarioError(p0[0], p0[1], p0[2], file=file, problems=problems) from None
