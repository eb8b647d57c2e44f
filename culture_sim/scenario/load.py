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
import hashlib
import re
from importlib import resources
from pathlib import Path
from typing import Any

import yaml

from .errors import ScenarioError, format_path
from .limits import check_run_count, check_run_memory
from .parts import check_scenario
from .paths import check_path, parse_path, set_path
from .runs import count_points
from .schema import Scenario
from .validate import validate_data

__all__ = [
    "load_scenario",
    "check_loaded",
    "load_yaml",
    "EMBEDDED_DEFAULT",
    "parse_override",
    "check_swept_paths",
    "check_limits",
]

#: The scenario `culture-sim run` runs when given no file.
EMBEDDED_DEFAULT = "embedded:quickstart"

MAX_FILE_BYTES = 5_000_000
#: Largest number of YAML nodes once every alias is expanded (an alias bomb exceeds it).
MAX_EXPANDED_NODES = 1_000_000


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
# --- overrides ------------------------------------------------------------------------------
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
    check_run_count(scenario, count_points(scenario))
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
    raw = _overridden(raw, overrides or [], display)
    scenario = _validated(raw, overrides or [], display)
    try:
        check_limits(scenario)
    except ScenarioError as e:
        raise e.with_file(display) from None
    scenario.set_origin(
        None if str(path).startswith("embedded:") else str(Path(path).resolve()),
        hashlib.sha256(data).hexdigest(),
        raw,
        display,
    )
    if check:
        check_loaded(scenario)
    return scenario


def _overridden(raw: dict, overrides: list[str], display: str) -> dict:
    """A copy of the scenario's mapping with the ``PATH=VALUE`` overrides applied."""
    raw = copy.deepcopy(raw)
    for text_override in overrides:
        try:
            parts, value = parse_override(text_override)
            set_path(raw, parts, value)
        except ScenarioError as e:
            raise e.with_file(display) from None
    return raw


def _validated(raw: dict, overrides: list[str], display: str) -> Scenario:
    """The validated scenario; an error in a value an override set names the override."""
    try:
        return validate_data(raw, file=display)
    except ScenarioError as e:
        set_paths = {format_path(parse_override(o)[0]): o for o in overrides}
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


def check_loaded(scenario: Scenario) -> None:
    """The check of :func:`load_scenario` (``check=True``), for a scenario loaded without it.

    Every run's agents and graph are built once
    (:func:`~culture_sim.scenario.parts.check_scenario`).

    Raises:
        ScenarioError: Naming the scenario's file, as :func:`load_scenario` does.
    """
    try:
        check_scenario(scenario)
    except ScenarioError as e:
        if scenario.file is None:  # not loaded from a file
            raise
        raise e.with_file(scenario.file) from None
