"""Observation graphs from a scenario's ``graph:`` block.

Every builder returns a ``networkx.DiGraph`` over agent ids in which an edge ``u -> v`` means
*v observes u*. Undirected sources (networkx generators, undirected GraphML, ``undirected:
true``) become mutual observation: both directions. Edge attribute ``weight`` (default 1) is
the attention probability weight of the model.

Examples:
    >>> g = build_graph({"kind": "ring"}, ["a", "b", "c"])
    >>> sorted(g.edges)
    [('a', 'b'), ('b', 'c'), ('c', 'a')]
    >>> g = build_graph({"kind": "generator", "name": "cycle_graph"}, ["x", "y", "z"])
    >>> g.number_of_edges()
    6
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Iterator
from pathlib import Path

import networkx as nx

from .errors import ScenarioError
from .limits import MAX_MAGNITUDE, check_graph_edges, check_graph_file, check_graph_memory
from .schema import agent_id_problem

__all__ = [
    "build_graph",
    "GENERATOR_ALLOW_LIST",
    "generator_params",
    "read_graph_file",
    "file_agent_ids",
]

#: networkx generators a scenario may name. Each is called with ``n`` = the number of agents
#: (as keyword), ``seed`` when it takes one, and the scenario's ``params``.
GENERATOR_ALLOW_LIST = (
    "watts_strogatz_graph",
    "newman_watts_strogatz_graph",
    "connected_watts_strogatz_graph",
    "barabasi_albert_graph",
    "dual_barabasi_albert_graph",
    "extended_barabasi_albert_graph",
    "powerlaw_cluster_graph",
    "erdos_renyi_graph",
    "gnp_random_graph",
    "fast_gnp_random_graph",
    "gnm_random_graph",
    "dense_gnm_random_graph",
    "random_regular_graph",
    "random_labeled_tree",
    "random_powerlaw_tree",
    "random_geometric_graph",
    "cycle_graph",
    "path_graph",
    "complete_graph",
    "wheel_graph",
    "circulant_graph",
    "gn_graph",
    "gnr_graph",
    "gnc_graph",
    "scale_free_graph",
    "random_k_out_graph",
)
_NOT_PARAMS = {
    "n",
    "seed",
    "create_using",
    "backend",
    "backend_kwargs",
    "initial_graph",
    "pos",
    "kernel",
    "pos_name",
}


def generator_params(name: str) -> list[str]:
    """The parameters a scenario may give the generator ``name``."""
    sig = inspect.signature(getattr(nx, name))
    return [
        p
        for p, v in sig.parameters.items()
        if p not in _NOT_PARAMS and v.kind not in (v.VAR_KEYWORD, v.VAR_POSITIONAL)
    ]


_WEIGHT = f"a weight: a finite number > 0 and at most {MAX_MAGNITUDE:g}"


def _weight(value, path: str, *, echo: bool = True) -> float:
    """A checked attention weight (finite, > 0, at most :data:`MAX_MAGNITUDE`).

    ``echo=False`` (values read from a file): the message says what is wrong with the value
    without repeating it, so that no file's content is ever printed.
    """
    try:
        w = float(value) if not isinstance(value, bool) else None
    except (TypeError, ValueError, OverflowError):
        w = None
    if w is not None and 0 < w <= MAX_MAGNITUDE:
        return w
    if w is None:
        what = "not a number"
    elif w != w:
        what = "nan"
    elif w in (float("inf"), float("-inf")):
        what = "infinite"
    elif w <= 0:
        what = "a number <= 0"
    else:
        what = f"a number above {MAX_MAGNITUDE:g}"
    raise ScenarioError(path, _WEIGHT, repr(value) if echo else what)


def _add_undirected(out: nx.DiGraph, u, v, d: dict) -> None:
    out.add_edge(u, v, **d)
    out.add_edge(v, u, **d)


def _relabel(
    g: nx.Graph, ids: list[str], path: str, what: str, undirected: bool = False
) -> nx.DiGraph:
    """A generator's nodes, in sorted order, become the agents in scenario order."""
    nodes = list(g.nodes)
    if len(nodes) != len(ids):
        raise ScenarioError(
            path, f"a graph of {len(ids)} nodes (one per agent)", f"{what} with {len(nodes)} nodes"
        )
    try:
        nodes = sorted(nodes)
    except TypeError:
        pass
    mapping = dict(zip(nodes, ids, strict=True))
    both = not g.is_directed() or undirected

    def edges():  # in the generator's edge order (what an agent's models' order follows)
        for u, v, d in g.edges(data=True):
            if u != v:
                d = {"weight": float(d["weight"])} if "weight" in d else {}
                yield mapping[u], mapping[v], d
                if both:
                    yield mapping[v], mapping[u], d

    out = nx.DiGraph()
    out.add_nodes_from(ids)
    out.add_edges_from(edges())
    return out


#: Most ``tries`` a generator may make (networkx's default is 100; ``random_powerlaw_tree``
#: draws a list of ``tries`` numbers at once, so the number bounds its memory).
MAX_TRIES = 10_000
#: Most dimensions of ``random_geometric_graph`` (it holds ``n x dim`` coordinates).
MAX_DIM = 100
#: Work budget of a generator's parameters: ``n x tries`` (each try redraws the graph or a
#: degree sequence) at most this.
MAX_GENERATOR_WORK = 10**8


def _whole(lo, hi):
    return ("int", lo, hi)


def _real(lo, hi):
    return ("float", lo, hi)


_P = _real(0.0, 1.0)
_POSITIVE = _real(0.0, MAX_MAGNITUDE)


def _tries(n: int) -> tuple:
    return _whole(1, max(1, min(MAX_TRIES, MAX_GENERATOR_WORK // max(n, 1))))


#: Per generator and parameter: ``(type, low, high)`` or a function of ``n`` giving it. Every
#: parameter a scenario may give is bounded here before networkx is called, so that the work
#: of building the graph is bounded by the number of agents.
_BOUNDS = {
    "watts_strogatz_graph": {"k": lambda n: _whole(0, max(n - 1, 0)), "p": _P},
    "newman_watts_strogatz_graph": {"k": lambda n: _whole(0, max(n - 1, 0)), "p": _P},
    "connected_watts_strogatz_graph": {
        "k": lambda n: _whole(0, max(n - 1, 0)),
        "p": _P,
        "tries": _tries,
    },
    "barabasi_albert_graph": {"m": lambda n: _whole(1, max(n - 1, 1))},
    "dual_barabasi_albert_graph": {
        "m1": lambda n: _whole(1, max(n - 1, 1)),
        "m2": lambda n: _whole(1, max(n - 1, 1)),
        "p": _P,
    },
    "extended_barabasi_albert_graph": {"m": lambda n: _whole(1, max(n - 1, 1)), "p": _P, "q": _P},
    "powerlaw_cluster_graph": {"m": lambda n: _whole(1, max(n - 1, 1)), "p": _P},
    "erdos_renyi_graph": {"p": _P, "directed": ("bool",)},
    "gnp_random_graph": {"p": _P, "directed": ("bool",)},
    "fast_gnp_random_graph": {"p": _P, "directed": ("bool",)},
    "gnm_random_graph": {"m": lambda n: _whole(0, n * (n - 1)), "directed": ("bool",)},
    "dense_gnm_random_graph": {"m": lambda n: _whole(0, n * (n - 1) // 2)},
    "random_regular_graph": {"d": lambda n: _whole(0, max(n - 1, 0))},
    "random_powerlaw_tree": {"gamma": _real(1.0, 1e3), "tries": _tries},
    "random_geometric_graph": {
        "radius": _POSITIVE,
        "dim": _whole(1, MAX_DIM),
        "p": _real(1.0, 1e3),
    },
    "circulant_graph": {"offsets": lambda n: ("list", 0, max(n - 1, 0))},
    "gnr_graph": {"p": _P},
    "scale_free_graph": {
        "alpha": _P,
        "beta": _P,
        "gamma": _P,
        "delta_in": _POSITIVE,
        "delta_out": _POSITIVE,
    },
    "random_k_out_graph": {
        "k": lambda n: _whole(0, n),
        "alpha": _real(0.0, MAX_MAGNITUDE),
        "self_loops": ("bool",),
    },
}


def _ball(radius: float, dim: int) -> float:
    """Share of the unit cube within ``radius`` of a point (at most 1)."""
    try:
        volume = math.pi ** (dim / 2) / math.gamma(dim / 2 + 1) * radius**dim
    except OverflowError:
        return 1.0
    return min(1.0, volume)


def _edge_estimate(name: str, params: dict, n: int) -> float:
    """Observation edges (directed, both ways for undirected) a generator makes, about."""
    all_pairs = n * (n - 1)
    k = params.get("k", 0)
    m = max(params.get("m", 0), params.get("m1", 0), params.get("m2", 0))
    rules = {
        "watts_strogatz_graph": n * k,
        "newman_watts_strogatz_graph": 2 * n * k,
        "connected_watts_strogatz_graph": n * k,
        "barabasi_albert_graph": 2 * m * n,
        "dual_barabasi_albert_graph": 2 * m * n,
        "extended_barabasi_albert_graph": 4 * m * n,
        "powerlaw_cluster_graph": 2 * m * n,
        "gnm_random_graph": 2 * m,
        "dense_gnm_random_graph": 2 * m,
        "random_regular_graph": params.get("d", 0) * n,
        "random_labeled_tree": 2 * n,
        "random_powerlaw_tree": 2 * n,
        "cycle_graph": 2 * n,
        "path_graph": 2 * n,
        "wheel_graph": 4 * n,
        "circulant_graph": 2 * n * len(params.get("offsets", [])),
        "gn_graph": 2 * n,
        "gnr_graph": 2 * n,
        "scale_free_graph": 4 * n,
        "random_k_out_graph": 2 * k * n,
    }
    if name in ("erdos_renyi_graph", "gnp_random_graph", "fast_gnp_random_graph"):
        return params.get("p", 1.0) * all_pairs
    if name == "random_geometric_graph":
        return _ball(params.get("radius", 1.0), params.get("dim", 2)) * all_pairs
    return rules.get(name, all_pairs)  # complete_graph, gnc_graph: up to every pair


def _short(value, limit: int = 60) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _whole_in(value, lo: int, hi: int) -> int | None:
    if isinstance(value, bool):
        return None
    if isinstance(value, float) and value.is_integer():
        value = int(value)
    return value if isinstance(value, int) and lo <= value <= hi else None


def _bounded(name: str, key: str, value, n: int):
    """``value`` of parameter ``key`` of generator ``name``, checked against its bounds.

    Raises:
        ScenarioError: The value is of the wrong type or outside the bounds (for ``n``
            agents), named ``graph.params.<key>``.
    """
    spec = _BOUNDS.get(name, {}).get(key)
    if spec is None:  # every allowed parameter has bounds; this one has none
        raise ScenarioError(f"graph.params.{key}", f"no parameter {key} for {name}", repr(key))
    if callable(spec):
        spec = spec(n)
    kind, where = spec[0], f"graph.params.{key}"
    if kind == "bool":
        if isinstance(value, bool):
            return value
        raise ScenarioError(where, "true or false", _short(value))
    lo, hi = spec[1], spec[2]
    if kind == "int":
        checked = _whole_in(value, lo, hi)
        if checked is None:
            raise ScenarioError(
                where, f"a whole number from {lo:,} to {hi:,} (for {n:,} agents)", _short(value)
            )
        return checked
    if kind == "list":
        ok = isinstance(value, list) and 0 < len(value) <= max(n, 1)
        if ok and all(_whole_in(v, lo, hi) is not None for v in value):
            return [int(v) for v in value]
        raise ScenarioError(
            where,
            f"a list of at most {max(n, 1):,} whole numbers from {lo:,} to {hi:,} "
            f"(for {n:,} agents)",
            _short(value),
        )
    w = None if isinstance(value, bool) or not isinstance(value, int | float) else float(value)
    if w is None or not lo <= w <= hi:
        raise ScenarioError(where, f"a number from {lo:g} to {hi:g}", _short(value))
    return w


def _generator(block: dict, ids: list[str], seed: int | None) -> nx.DiGraph:
    name = block["name"]
    if name not in GENERATOR_ALLOW_LIST or not hasattr(nx, name):
        raise ScenarioError(
            "graph.name",
            "a networkx generator from the allow-list (" + ", ".join(GENERATOR_ALLOW_LIST) + ")",
            repr(name),
        )
    allowed = generator_params(name)
    params = dict(block.get("params") or {})
    for key, value in params.items():
        if key not in allowed:
            raise ScenarioError(
                f"graph.params.{key}",
                f"a parameter of {name} ({', '.join(allowed) or 'none'})",
                repr(key),
            )
        if not isinstance(value, int | float | bool | str | list):
            raise ScenarioError(
                f"graph.params.{key}", "a number, boolean, string or list", type(value).__name__
            )
    n = len(ids)
    for key, value in params.items():
        params[key] = _bounded(name, key, value, n)
    check_graph_edges(_edge_estimate(name, params, n), "graph.params", f"{name} on {n:,} agents")
    sig = inspect.signature(getattr(nx, name)).parameters
    kwargs = dict(params)
    kwargs["n"] = len(ids)
    if "seed" in sig:
        kwargs["seed"] = block.get("seed") if block.get("seed") is not None else seed
    try:
        g = getattr(nx, name)(**kwargs)
    except (nx.NetworkXException, ValueError, TypeError, ZeroDivisionError) as e:
        missing = [
            p for p in allowed if sig[p].default is inspect.Parameter.empty and p not in params
        ]
        hint = f" (required: {', '.join(missing)})" if missing else ""
        raise ScenarioError(
            "graph.params", f"parameters {name} accepts{hint}", f"networkx said: {e}"
        ) from None
    if g.is_multigraph():
        g = nx.DiGraph(g) if g.is_directed() else nx.Graph(g)
    out = _relabel(g, ids, "graph", f"{name}", bool(block.get("undirected")))
    # the generator's graph is in a reference cycle (its cached views refer back to it), and
    # runs pause the cyclic collector (scenario.collector): empty it now, or its nodes and edges
    # stay until the run ends (about 0.6 KB per arm on a Watts-Strogatz population)
    g.clear()
    return out


def _format_of(p: Path, fmt: str) -> str:
    if fmt != "auto":
        return fmt
    return "graphml" if p.suffix.lower() in (".graphml", ".xml") else "edgelist"


def _edge_lines(p: Path) -> Iterator[tuple[int, list[str]]]:
    """``(line number, fields)`` of each edge line of an edge list, read line by line.

    Raises:
        ScenarioError: A line that is not ``u v`` or ``u v weight``, or a file that is not
            UTF-8 (located by line, never quoted).
    """
    lineno = 0
    try:
        with open(p, encoding="utf-8") as fh:
            for lineno, line in enumerate(fh, 1):
                line = line.split("#", 1)[0].strip()
                if not line:
                    continue
                parts = line.replace(",", " ").split()
                if len(parts) not in (2, 3):
                    # the number of fields only: the file's content is never shown
                    raise ScenarioError(
                        f"graph.path (line {lineno})",
                        "'u v' or 'u v weight'",
                        f"{len(parts)} fields",
                    )
                yield lineno, parts
    except UnicodeDecodeError:
        raise ScenarioError(
            f"graph.path (line {lineno + 1})", "a UTF-8 edge-list file", repr(str(p))
        ) from None


def _checked_file(path: str) -> Path:
    p = Path(path)
    if not p.is_file():
        raise ScenarioError("graph.path", "an existing GraphML or edge-list file", repr(path))
    check_graph_file(p)
    return p


def file_agent_ids(path: str, fmt: str = "auto") -> list[str]:
    """The agent ids a population on this graph file gets, in order.

    Nodes named ``0 .. n-1`` (in any order) keep numbering the agents (agent ``k`` is node
    ``k``); any other names become the agents in file order (first appearance in an edge list),
    with the names as ids. An edge list's names are read line by line, without its graph.
    """
    p = _checked_file(path)
    if _format_of(p, fmt) == "graphml":
        names = list(read_graph_file(path, fmt).nodes)
    else:
        seen: dict[str, None] = {}
        for _, parts in _edge_lines(p):
            seen.setdefault(parts[0])
            seen.setdefault(parts[1])
        names = list(seen)
    numbered = [str(k) for k in range(len(names))]
    if sorted(names) == sorted(numbered):
        return numbered
    for name in names:
        problem = agent_id_problem(name)
        if problem:  # located, never quoted: the file's content is not shown
            where = place_in_file(path, fmt, name)
            raise ScenarioError(f"graph.path ({where})", f"node names that are {problem[3:]}")
    return names


def place_in_file(path: str, fmt: str, name: str) -> str:
    """Where node ``name`` first appears in a graph file (for messages, never its content)."""
    p = Path(path)
    if _format_of(p, fmt) == "graphml":
        nodes = list(read_graph_file(path, fmt).nodes)
        return f"node {nodes.index(name) + 1} of the file" if name in nodes else "the file"
    for lineno, parts in _edge_lines(p):
        if name in parts[:2]:
            return f"line {lineno}"
    return "the file"


def read_graph_file(path: str, fmt: str = "auto", undirected: bool = False) -> nx.DiGraph:
    """Read a GraphML or edge-list file into an observation DiGraph over string node names.

    The file's size is checked first (:func:`~culture_sim.scenario.limits.check_graph_file`);
    an edge list is read line by line, so that the memory is that of the graph alone.
    """
    p = _checked_file(path)
    out = nx.DiGraph()
    if _format_of(p, fmt) == "graphml":
        try:
            g = nx.read_graphml(p)
        except Exception as e:  # noqa: BLE001 - any parse problem is a scenario error
            # the type only: parser messages may quote the file, whose content is never shown
            raise ScenarioError(
                "graph.path", "a readable GraphML file", f"a {type(e).__name__}"
            ) from None
        out.add_nodes_from((str(n), d) for n, d in g.nodes(data=True))  # e.g. prestige
        for k, (u, v, d) in enumerate(g.edges(data=True)):
            w = {}
            if "weight" in d:
                w["weight"] = _weight(d["weight"], f"graph.path (edge {k + 1})", echo=False)
            if g.is_directed() and not undirected:
                out.add_edge(str(u), str(v), **w)
            else:
                _add_undirected(out, str(u), str(v), w)
        return out
    check_graph_memory(p, sum(1 for _ in _edge_lines(p)))  # counted before it is built
    for lineno, parts in _edge_lines(p):
        d = {}
        if len(parts) == 3:
            d["weight"] = _weight(parts[2], f"graph.path (line {lineno})", echo=False)
        if undirected:
            _add_undirected(out, parts[0], parts[1], d)
        else:
            out.add_edge(parts[0], parts[1], **d)
    return out


def _agent_ref(value, ids: set, path: str, id_list: list[str]) -> str:
    if isinstance(value, bool) or not isinstance(value, str | int):
        raise ScenarioError(path, "an agent id", repr(value))
    name = str(value)
    if name not in ids:
        shown = ", ".join(id_list[:8]) + (", ..." if len(id_list) > 8 else "")
        raise ScenarioError(path, f"an agent id (one of: {shown})", repr(value))
    return name


def build_graph(block: dict, ids: list[str], seed: int | None = None) -> nx.DiGraph:
    """The observation graph described by a ``graph:`` block (plain data) over ``ids``.

    Args:
        block: The scenario's graph block (``kind`` and its keys).
        ids: Agent ids in scenario order.
        seed: Seed for random generators that the block does not seed itself.

    Raises:
        ScenarioError: An unknown agent, generator, parameter or file (paths start ``graph``).
    """
    kind = block.get("kind", "chain")
    g = nx.DiGraph()
    g.add_nodes_from(ids)
    idset = set(ids)
    if kind == "chain":
        g.add_edges_from(zip(ids, ids[1:], strict=False))
    elif kind == "ring":
        if len(ids) > 1:
            g.add_edges_from(zip(ids[-1:] + ids[:-1], ids, strict=True))
    elif kind == "star":
        center = block.get("center")
        center = ids[0] if center is None else _agent_ref(center, idset, "graph.center", ids)
        for a in ids:
            if a != center:
                g.add_edge(center, a)
                if block.get("mutual"):
                    g.add_edge(a, center)
    elif kind == "complete":
        check_graph_edges(
            len(ids) * (len(ids) - 1), "graph.kind", f"complete on {len(ids):,} agents"
        )
        g.add_edges_from((u, v) for u in ids for v in ids if u != v)
    elif kind == "edges":
        _add_listed_edges(g, block, idset, ids)
    elif kind == "generator":
        g = _generator(block, ids, seed)
    elif kind == "file":
        _add_file_graph(g, block, idset, ids)
    else:  # the schema refuses other kinds
        raise ScenarioError("graph.kind", "a known graph kind", repr(kind))
    return g


def _add_listed_edges(g: nx.DiGraph, block: dict, idset: set, ids: list[str]) -> None:
    """Add the edges of an ``edges`` block (``[u, v]`` or ``[u, v, weight]``) to ``g``."""
    for k, edge in enumerate(block["edges"]):
        u = _agent_ref(edge[0], idset, f"graph.edges[{k}][0]", ids)
        v = _agent_ref(edge[1], idset, f"graph.edges[{k}][1]", ids)
        if u == v:
            raise ScenarioError(
                f"graph.edges[{k}]", "an edge between two different agents", repr(edge)
            )
        d = {}
        if len(edge) == 3:
            if not isinstance(edge[2], int | float):
                raise ScenarioError(f"graph.edges[{k}][2]", _WEIGHT, repr(edge[2]))
            d["weight"] = _weight(edge[2], f"graph.edges[{k}][2]")
        if block.get("undirected"):
            _add_undirected(g, u, v, d)
        else:
            g.add_edge(u, v, **d)


def _add_file_graph(g: nx.DiGraph, block: dict, idset: set, ids: list[str]) -> None:
    """Add the nodes' attributes and the edges of a ``file`` block's graph to ``g``."""
    read = read_graph_file(
        block["path"], block.get("format", "auto"), bool(block.get("undirected"))
    )
    unknown = [n for n in read.nodes if n not in idset]
    if unknown:
        shown = ", ".join(ids[:8]) + (", ..." if len(ids) > 8 else "")
        where = place_in_file(block["path"], block.get("format", "auto"), unknown[0])
        raise ScenarioError(
            "graph.path",
            f"node names that are agent ids ({shown})",
            f"{len(unknown)} other node name(s), the first at {where}",
        )
    for n, d in read.nodes(data=True):
        g.nodes[n].update(d)
    g.add_edges_from((u, v, d) for u, v, d in read.edges(data=True) if u != v)
