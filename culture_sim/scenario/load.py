"""Loading scenario files: safe YAML, overrides, validation, structural checks.

:func:`load_scenario` reads a file (or the embedded default), refuses anything that is not a
UTF-8 YAML mapping of plain data (no tags building Python objects, no alias bombs, no
duplicate keys), applies ``--set PATH=VALUE`` overrides, validates the result against
:class:`~culture_sim.scenario.schema.Scenario`, then builds every run's agents and graph once
to check what only the whole scenario can tell (behaviours against their arms, edges against
the agent ids, the protocol against the graph). Any problem raises :class:`ScenarioError`
naming the file, the field path and what was expected.

Examples:
    >>> s = load_scenario("embedded:quickstart")
    >>> s.name
    'chain-3-2-3'
"""

from __future__ import annotations

import copy
import functools
import hashlib
import re
import types
import typing
from importlib import resources
from pathlib import Path
from typing import Annotated, Any, Union

import yaml
from pydantic import BaseModel, ValidationError

from .errors import ScenarioError, format_path
from .limits import check_run_count, check_run_memory
from .schema import UNION_TAGS, Scenario

__all__ = [
    "load_scenario",
    "check_loaded",
    "load_yaml",
    "parse_path",
    "set_path",
    "validate_data",
    "ScenarioError",
    "EMBEDDED_DEFAULT",
    "parse_override",
    "check_path",
    "keys_at",
    "expects_mapping",
    "short_names",
    "LAYOUT_KEYS",
    "check_swept_paths",
]

#: The scenario `culture-sim run` runs when given no file.
EMBEDDED_DEFAULT = "embedded:quickstart"

MAX_FILE_BYTES = 5_000_000
#: Largest number of YAML nodes once every alias is expanded (an alias bomb exceeds it).
MAX_EXPANDED_NODES = 1_000_000
#: Paths a sweep or ``--set`` may not change.
FROZEN_PATHS = {"name", "sweep", "design", "replicates", "seed", "output"}


# --- YAML -------------------------------------------------------------------------------------
class _Loader(yaml.SafeLoader):
    """SafeLoader refusing duplicate keys (and, via SafeLoader, every Python tag)."""


def _construct_mapping(loader, node, deep=False):
    loader.flatten_mapping(node)
    seen = {}
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=True)
        try:
            hash(key)
        except TypeError:
            raise yaml.constructor.ConstructorError(
                None, None, "expected a plain key (a string or number)", key_node.start_mark
            ) from None
        if key in seen:
            raise yaml.constructor.ConstructorError(
                None, None, f"expected each key once; {key!r} is repeated", key_node.start_mark
            )
        seen[key] = True
    return yaml.SafeLoader.construct_mapping(loader, node, deep=deep)


_Loader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)
# YAML 1.1 reads 1e-3 (no dot) as a string; scenarios mean a number, as in YAML 1.2 and JSON.
_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"),
    list("-+0123456789"),
)


def _expanded_size(node, limit: int, shared: list | None = None) -> int:
    """Nodes in the document with every alias expanded (stops counting past ``limit``).

    ``shared[0]`` is set when some node is reached more than once (the file uses aliases).
    """
    shared = shared if shared is not None else [False]
    memo: dict[int, int] = {}

    def size(n) -> int:
        key = id(n)
        if key in memo:
            shared[0] = True
            return memo[key]
        memo[key] = limit + 1  # a node being sized (a recursive alias) counts as too large
        if isinstance(n, yaml.SequenceNode):
            total = 1 + sum(size(c) for c in n.value)
        elif isinstance(n, yaml.MappingNode):
            total = 1 + sum(size(k) + size(v) for k, v in n.value)
        else:
            total = 1
        total = min(total, limit + 1)
        memo[key] = total
        return total

    return size(node)


def _mark(mark) -> str:
    return f"line {mark.line + 1}, column {mark.column + 1}" if mark else ""


def load_yaml(text: str, file: str | None = None) -> Any:
    """Parse YAML text safely (plain data only, aliases bounded, no duplicate keys)."""
    try:
        loader = _Loader(text)
        try:
            node = loader.get_single_node()
            if node is None:
                return None
            aliases = [False]
            if _expanded_size(node, MAX_EXPANDED_NODES, aliases) > MAX_EXPANDED_NODES:
                why = (
                    " once aliases are expanded (this looks like an alias bomb)"
                    if aliases[0]
                    else " (values, list items and keys; a scenario is much smaller)"
                )
                raise ScenarioError(
                    "", f"at most {MAX_EXPANDED_NODES:,} YAML nodes{why}", file=file
                )
            return loader.construct_document(node)
        finally:
            loader.dispose()
    except yaml.constructor.ConstructorError as e:
        tag = getattr(e, "problem", "") or ""
        if "constructor for the tag" in tag:
            found = tag.split("tag", 1)[-1].strip()
            raise ScenarioError(
                f"({_mark(e.problem_mark)})",
                "plain YAML data (no tags that build Python objects)",
                f"the tag {found}",
                file=file,
            ) from None
        raise ScenarioError(f"({_mark(e.problem_mark)})", tag or str(e), file=file) from None
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        problem = getattr(e, "problem", None) or str(e)
        raise ScenarioError(
            f"({_mark(mark)})" if mark else "", f"well-formed YAML ({problem})", file=file
        ) from None
    except RecursionError:
        raise ScenarioError("", "YAML nested less deeply", file=file) from None


def _read_text(path: str) -> tuple[str, bytes, str]:
    """(display name, bytes, text) of a scenario file or the embedded default."""
    if path.startswith("embedded:"):
        name = path.split(":", 1)[1]
        try:
            data = resources.files("culture_sim").joinpath("data", f"{name}.yaml").read_bytes()
        except (FileNotFoundError, OSError):
            raise ScenarioError(
                "", "an embedded scenario name (quickstart)", repr(name), file=path
            ) from None
        display = f"<embedded {name}.yaml>"
    else:
        p = Path(path)
        display = str(path)
        if not p.is_file():
            raise ScenarioError("", "an existing scenario file", file=display)
        if p.stat().st_size > MAX_FILE_BYTES:
            raise ScenarioError("", f"a file of at most {MAX_FILE_BYTES:,} bytes", file=display)
        data = p.read_bytes()
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as e:
        raise ScenarioError(
            "", "UTF-8 text", f"byte 0x{data[e.start]:02x} at offset {e.start}", file=display
        ) from None
    text = text.removeprefix("\ufeff")
    if "\x00" in text:
        raise ScenarioError("", "UTF-8 text", "a NUL character", file=display)
    return display, data, text


# --- paths and overrides ----------------------------------------------------------------------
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


def _alternatives(tp) -> list[tuple[Any, tuple]]:
    """The concrete types a (possibly Annotated / Optional / union) type stands for."""
    origin = typing.get_origin(tp)
    if origin is Annotated:
        inner, *meta = typing.get_args(tp)
        tags = tuple(getattr(m, "tag", None) for m in meta if hasattr(m, "tag"))
        return [(t, tags + tg) for t, tg in _alternatives(inner)]
    if origin in (Union, types.UnionType):
        return [x for a in typing.get_args(tp) for x in _alternatives(a)]
    if tp is type(None):
        return []
    return [(tp, ())]


def _step(tp_list: list, part) -> list:
    out = []
    for tp in tp_list:
        for t, tags in _alternatives(tp):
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


def keys_at(loc) -> list[str]:
    """The keys the schema allows in the mapping at ``loc`` (for 'unknown key' messages).

    Examples:
        >>> keys_at(["turnover"])
        ['every', 'fraction', 'count', 'who', 'embodiment']
    """
    tps: list = [Scenario]
    for part in loc:
        tps = _step(tps, part)
    keys: list[str] = []
    for tp in tps:
        for t, _ in _alternatives(tp):
            if isinstance(t, type) and issubclass(t, BaseModel):
                keys += [k for k in t.model_fields if k not in keys]
    return keys


def expects_mapping(parts: list) -> bool:
    """Whether the schema wants a mapping at ``parts`` and no string can stand for it there.

    Examples:
        >>> expects_mapping(["turnover"]), expects_mapping(["alice", "correspondence"])
        (True, False)
    """
    tps: list = [Scenario]
    for part in parts:
        tps = _step(tps, part)
    kinds = [t for tp in tps for t, _ in _alternatives(tp)]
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
        nxt = _step(tps, part)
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


def parse_override(text: str) -> tuple[list, Any]:
    """``"alice.looseness=0.2"`` -> (parts, 0.2); the value is read as YAML."""
    if "=" not in text:
        raise ScenarioError("--set", "PATH=VALUE (e.g. alice.looseness=0.2)", repr(text))
    path, value_text = text.split("=", 1)
    try:
        parts = parse_path(path)
    except ValueError as e:
        raise ScenarioError(f"--set {path}", str(e)) from None
    problem = check_path(parts)
    if problem:
        raise ScenarioError(f"--set {path}", problem)
    try:
        value = load_yaml(value_text, file=None) if value_text.strip() else ""
    except ScenarioError as e:
        raise ScenarioError(f"--set {path}", f"a YAML value ({e.expected})") from None
    return parts, value


# --- validation -------------------------------------------------------------------------------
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


def check_swept_paths(scenario: Scenario) -> None:
    """Each path of ``sweep`` and ``design.parameters`` sets its own value, once.

    Paths are compared once parsed (``agents[1].lengths[0]`` is ``agents.1.lengths.0``): two
    spellings of one key, or a path and a path inside it (``alice`` and
    ``alice.looseness``), would set one value twice and label the runs with the value that
    was overwritten.

    Raises:
        ScenarioError: Naming the second path and the first.
    """
    named = [("sweep", p) for p in scenario.sweep]
    if scenario.design is not None:
        named += [("design.parameters", p) for p in scenario.design.parameters]
    seen: list[tuple[tuple, str, str]] = []
    for block, path in named:
        try:
            parts = tuple(parse_path(path))
        except ValueError:
            continue  # reported where the path is set
        for other, oblock, opath in seen:
            n = min(len(parts), len(other))
            if parts[:n] == other[:n]:
                how = "another spelling of" if len(parts) == len(other) else "inside or around"
                raise ScenarioError(
                    format_path((*block.split("."), path)),
                    f"a path that is not {how} {oblock} {opath!r} (both would set the same "
                    "value, and the runs would be labelled with the one overwritten)",
                    repr(path),
                )
        seen.append((parts, block, path))


def check_limits(scenario: Scenario) -> None:
    """The limits that need no run built: number of runs; memory when no demonstrator.

    (With demonstrators, the exposure's length is their behaviour's, checked when the runs'
    agents are built.) The swept paths are checked first (:func:`check_swept_paths`).
    """
    check_swept_paths(scenario)
    check_run_count(scenario)
    if scenario.agents is not None:
        if any(a.behaviour is not None for a in scenario.agents):
            return
        agents, joints = len(scenario.agents), max(len(a.lengths) for a in scenario.agents)
    else:
        pop = scenario.population
        if pop.demonstrators:
            return
        agents, joints = pop.size, max(len(e.lengths) for e in pop.embodiments)
    check_run_memory(
        scenario,
        agents=agents,
        ticks=scenario.ticks_per_exposure,
        joints=joints,
        field="ticks_per_exposure",
    )


def load_scenario(
    path: str | Path = EMBEDDED_DEFAULT, overrides: list[str] | None = None, *, check: bool = True
) -> Scenario:
    """Read, validate and check a scenario file.

    Args:
        path: A YAML file, or ``"embedded:quickstart"`` for the packaged default.
        overrides: ``PATH=VALUE`` strings (``--set``), applied before validation.
        check: Also build every run's agents and graph to check them (the default).

    Returns:
        The validated :class:`~culture_sim.scenario.schema.Scenario` (its ``source``,
        ``sha256`` and raw content are kept for the run's manifest).

    Raises:
        ScenarioError: With the file, the field path and what was expected.
    """
    display, data, text = _read_text(str(path))
    raw = load_yaml(text, file=display)
    if not isinstance(raw, dict):
        validate_data(raw, file=display)  # raises the "not a mapping" error
    raw = copy.deepcopy(raw)
    for text_override in overrides or []:
        try:
            parts, value = parse_override(text_override)
            set_path(raw, parts, value)
        except ScenarioError as e:
            raise e.with_file(display) from None
    try:
        scenario = validate_data(raw, file=display)
    except ScenarioError as e:
        set_paths = {format_path(parse_override(o)[0]): o for o in overrides or []}
        origin = [
            o
            for p, o in set_paths.items()
            if e.path == p or e.path.startswith(p + ".") or e.path.startswith(p + "[")
        ]
        if origin:
            raise ScenarioError(
                e.path, f"{e.expected} (set by --set {origin[0]})", e.got, file=display
            ) from None
        raise
    try:
        check_limits(scenario)
    except ScenarioError as e:
        raise e.with_file(display) from None
    scenario._source = None if str(path).startswith("embedded:") else str(Path(path).resolve())
    scenario._sha256 = hashlib.sha256(data).hexdigest()
    scenario._raw = raw
    scenario._file = display
    if check:
        check_loaded(scenario)
    return scenario


def check_loaded(scenario: Scenario) -> None:
    """The check of :func:`load_scenario` (``check=True``), for a scenario loaded without it.

    Every run's agents and graph are built once
    (:func:`~culture_sim.scenario.build.check_scenario`).

    Raises:
        ScenarioError: Naming the scenario's file, as :func:`load_scenario` does.
    """
    from .build import check_scenario

    try:
        check_scenario(scenario)
    except ScenarioError as e:
        if scenario._file is None:  # not loaded from a file
            raise
        raise e.with_file(scenario._file) from None
