"""The checks of one run's agents against its graph, and the imitators the graph leaves out.

What only the agents and the graph together show: an imitator observing nobody, a
generational protocol on a graph with cycles or without a path from a demonstrator, a
correspondence matrix that does not fit an imitator and its models, a prestige attribute
missing from a node, a registered generating mechanism asked of the fast engine.
:func:`drop_isolated` leaves out the imitators that observe nobody
(``isolated_imitators: drop``).
"""

from __future__ import annotations

import networkx as nx

from ..engine.contract import BUILTIN_GENERATORS
from ..rabit.correspondence import correspondence_matrix
from .errors import ScenarioError
from .schema import Scenario

__all__ = [
    "check_engine",
    "check_graph",
    "check_correspondences",
    "check_prestige",
    "drop_isolated",
]


def check_engine(sc: Scenario, specs) -> None:
    """The fast engine runs the built-in generating mechanisms only."""
    if sc.engine != "fast":
        return
    custom = sorted(
        {s.alice.generator for s in specs if not s.is_demonstrator} - set(BUILTIN_GENERATORS)
    )
    if custom:
        raise ScenarioError(
            "engine",
            "auto or reference for registered generating "
            f"mechanisms ({', '.join(custom)}): the fast engine runs the "
            "built-in ones only",
            "'fast'",
        )


def drop_isolated(specs, graph) -> list[int]:
    """Remove imitators that observe nobody, repeatedly (``isolated_imitators: drop``).

    Dropping an agent removes its out-edges, which may leave another imitator observing
    nobody: that one goes too, until every imitator left has a model. Returns the positions
    of the agents kept.

    Raises:
        ScenarioError: No imitator is left.
    """
    keep = list(range(len(specs)))
    while True:
        gone = [k for k in keep if not specs[k].is_demonstrator and not graph.pred[specs[k].id]]
        if not gone:
            break
        graph.remove_nodes_from(specs[k].id for k in gone)
        keep = [k for k in keep if k not in set(gone)]
    if not any(not specs[k].is_demonstrator for k in keep):
        raise ScenarioError(
            "isolated_imitators",
            "a graph on which some imitator observes somebody (drop leaves out every "
            "imitator that observes nobody, and here that is every one of them)",
            "'drop'",
        )
    return keep


def check_graph(sc: Scenario, specs, paths, graph) -> None:
    """Every imitator observes somebody; a generational graph is acyclic and reaches them all.

    Raises:
        ScenarioError: An imitator observing nobody; for the generational protocol no
            demonstrator, a cycle, or an imitator no demonstrator reaches.
    """
    generational = sc.protocol == "generational"
    for s, p in zip(specs, paths, strict=True):
        # (graph.pred, not graph.in_degree: a degree view refers back to its graph, and that
        # cycle would keep the graph until the cyclic collector runs, see execute_run)
        if not s.is_demonstrator and not graph.pred[s.id]:
            if generational:
                raise ScenarioError(
                    "graph",
                    f"a path from a demonstrator to imitator {s.id!r} "
                    f"({p}) for the generational protocol; it observes nobody "
                    "(u -> v means v observes u)",
                )
            raise ScenarioError(
                "graph",
                f"an in-edge for imitator {s.id!r} ({p}): it "
                "observes nobody (u -> v means v observes u; isolated_imitators: drop "
                "leaves such imitators out; a directed generator takes undirected: true)",
            )
    if generational:
        _check_generational(specs, paths, graph)


def _check_generational(specs, paths, graph) -> None:
    """A generational graph has a demonstrator, no cycle, and reaches every imitator."""
    demos = [s.id for s in specs if s.is_demonstrator]
    if not demos:
        raise ScenarioError(
            "protocol",
            "a demonstrator for the generational protocol "
            "(an agent with a behaviour), or protocol: concurrent",
        )
    if not nx.is_directed_acyclic_graph(graph):
        cycle = [u for u, _ in nx.find_cycle(graph)]
        raise ScenarioError(
            "graph",
            "a graph without cycles for the generational protocol (or protocol: concurrent)",
            "the cycle " + " -> ".join(cycle + cycle[:1]),
        )
    reached = set(demos)
    for d in demos:
        reached |= nx.descendants(graph, d)
    for s, p in zip(specs, paths, strict=True):
        if s.id not in reached:
            raise ScenarioError(
                "graph",
                f"a path from a demonstrator to imitator {s.id!r} "
                f"({p}) for the generational protocol",
            )


def check_correspondences(specs, graph, corr_paths: dict[int, str]) -> None:
    """A matrix (or partial list) must fit the imitator and every model it may watch."""
    n_joints = {s.id: len(s.lengths) for s in specs}
    for k, path in corr_paths.items():
        s = specs[k]
        if s.alice.correspondence.kind not in ("matrix", "partial"):
            continue
        for u in sorted(graph.predecessors(s.id)):
            try:
                correspondence_matrix(s.alice.correspondence, len(s.lengths), n_joints[str(u)])
            except ValueError as e:
                raise ScenarioError(
                    path, f"a correspondence that fits agent {s.id} and its model {u}: {e}"
                ) from None


def check_prestige(specs, tpaths, graph) -> None:
    """A prestige attribute must be a number > 0 on every node."""
    checked = {"in_degree"}
    for s, tp in zip(specs, tpaths, strict=True):
        t = s.transmission
        if s.is_demonstrator or t.choice != "prestige" or t.prestige in checked:
            continue
        checked.add(t.prestige)
        for a in graph.nodes:
            v = graph.nodes[a].get(t.prestige)
            if isinstance(v, bool) or not isinstance(v, int | float) or not v > 0:
                raise ScenarioError(
                    f"{tp}.prestige",
                    "in_degree or a node attribute that is a number > 0 on every node "
                    f"(node {a} has {t.prestige} = {v!r})",
                    repr(t.prestige),
                )
