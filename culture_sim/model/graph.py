"""The observation graph as the model reads it: edge arrays, distances, components, reach.

The graph is a ``networkx.DiGraph`` over agent ids: an edge ``u -> v`` means *v observes u*.
The model reads it once, while it is built, into an :class:`ObservationGraph` of numpy
arrays (each agent's models are a segment of one predecessor array, not a list per agent);
everything it later asks of the graph (who watches whom, hop distances from the
demonstrators, components, which tradition can reach whom) is read from those arrays.
"""

from __future__ import annotations

import itertools
import operator
from collections.abc import Sequence
from functools import cached_property

import networkx as nx
import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import breadth_first_order

from ..measures.classes import roots_nb, unite_nb

__all__ = [
    "NARROW_LEVEL",
    "ObservationGraph",
    "Segments",
    "generations",
    "lagged_depths",
    "observation_graph",
]

#: Levels of the graph search narrower than this are taken one arm at a time
#: (:meth:`ObservationGraph.hops`).
NARROW_LEVEL = 64


class Segments(Sequence):
    """Segment ``i`` of ``values``: ``values[offsets[i]:offsets[i + 1]]`` (a view, made on use)."""

    __slots__ = ("values", "offsets")

    def __init__(self, values: np.ndarray, offsets: np.ndarray):
        self.values, self.offsets = values, offsets

    def __len__(self) -> int:
        return len(self.offsets) - 1

    def __getitem__(self, i):
        if not isinstance(i, int | np.integer):
            raise TypeError("a segment index is an integer")
        if not -len(self) <= i < len(self):
            raise IndexError(i)
        i %= len(self)
        return self.values[self.offsets[i] : self.offsets[i + 1]]


def observation_graph(graph: nx.DiGraph | None, ids: list[str]) -> nx.DiGraph:
    """The observation graph over ``ids``: ``graph`` itself when it already is one.

    ``None`` gives a chain in the order of ``ids``. A graph whose nodes are the ids in order,
    without self-loops, is returned as it is (a copy would cost more than the rest of
    building a large population, and the model never changes its graph); any other is
    copied over the ids (names as ``str``, node attributes kept, self-loops left out).
    """
    if graph is None:
        graph = nx.DiGraph()
        graph.add_nodes_from(ids)
        graph.add_edges_from(zip(ids, ids[1:], strict=False))
    if not isinstance(graph, nx.DiGraph):
        raise TypeError("graph must be a networkx.DiGraph (u -> v: v observes u)")
    if list(graph) == ids and nx.number_of_selfloops(graph) == 0:
        return graph
    unknown = sorted(set(map(str, graph.nodes)) - set(ids))
    if unknown:
        raise ValueError(f"graph names unknown agents: {unknown[:5]}")
    g = nx.DiGraph()
    g.add_nodes_from(ids)
    for u, d in graph.nodes(data=True):  # node attributes (prestige) are kept
        g.nodes[str(u)].update(d)
    g.add_edges_from((str(u), str(v), d) for u, v, d in graph.edges(data=True) if u != v)
    return g


def _narrow_level(frontier, d, off, targets, hops, origin) -> np.ndarray:
    """One level ``d`` of :meth:`ObservationGraph.hops` from the arms ``frontier``, in Python.

    The same as the numpy level: an arm first reached at ``d`` takes hops ``d`` and the least
    origin among the frontier arms that reach it. Returns the next frontier, sorted.
    """
    reached = {}
    for u in frontier:
        o = int(origin[u])
        for v in targets[off[u] : off[u + 1]]:
            if hops[v] < 0 and o < reached.get(v, o + 1):
                reached[v] = o
    nxt = sorted(reached)
    for v in nxt:
        hops[v] = d
        origin[v] = reached[v]
    return np.array(nxt, dtype=np.int64)


class ObservationGraph:
    """The edges of an observation graph as arrays, read once.

    Attributes:
        src, dst: Agent indices of each edge (``src -> dst``: dst observes src), in the
            graph's edge order.
        pred_src, pred_w: The same edges by target, each target's sources sorted, and their
            weights (1 where none); target ``v``'s from ``pred_off[v]`` to ``pred_off[v + 1]``.
        models, weights: Each agent's models (sorted predecessors) and their edge weights,
            segments of ``pred_src`` and ``pred_w``.

    Args:
        graph: The observation graph (:func:`observation_graph`).
        index: ``{agent id: index}``, in node order.
    """

    def __init__(self, graph: nx.DiGraph, index: dict[str, int]):
        n = len(index)
        # networkx's own successor dicts (what graph.edges walks), read by C-level maps: a
        # sixth of the time of a view's (u, v, weight) per edge at 10^5 arms
        succ = graph._succ
        chain = itertools.chain.from_iterable
        out = np.fromiter(map(len, succ.values()), dtype=np.int64, count=len(succ))
        m = int(out.sum())
        self.n_agents = n
        self.src = np.repeat(np.fromiter(map(index.__getitem__, succ), dtype=np.int64), out)
        self.dst = np.fromiter(map(index.__getitem__, chain(succ.values())), np.int64, count=m)
        data = chain(map(operator.methodcaller("values"), succ.values()))
        w = np.array(list(map(operator.methodcaller("get", "weight", 1.0), data)), float)
        order = np.lexsort((self.src, self.dst))
        self.pred_src, self.pred_w = self.src[order], w[order]
        self.pred_off = np.zeros(n + 1, dtype=np.int64)
        np.cumsum(np.bincount(self.dst, minlength=n), out=self.pred_off[1:])
        self.models = Segments(self.pred_src, self.pred_off)
        self.weights = Segments(self.pred_w, self.pred_off)

    @property
    def n_edges(self) -> int:
        """The number of edges."""
        return len(self.src)

    def in_degree(self) -> list[int]:
        """How many models each agent observes."""
        return np.diff(self.pred_off).tolist()

    def observers(self) -> np.ndarray:
        """How many observe each agent (its out-degree in the graph)."""
        return np.bincount(self.src, minlength=self.n_agents)

    def hops(self, sources: Sequence[int]) -> tuple[np.ndarray, np.ndarray]:
        """Hops from the nearest of ``sources`` to each agent (-1: none reaches it), and which.

        A breadth-first search from all sources at once, a level at a time over the edge
        arrays. An agent's origin is the first source (in agent order) at its distance: the
        least origin among its predecessors one hop nearer (a source's own is itself). A wide
        level is taken in a few numpy calls; a level narrower than :data:`NARROW_LEVEL` arms
        one arm at a time in Python, since numpy's cost per call would otherwise make a long
        chain (one arm a level) quadratic-looking: 10^5 levels.
        """
        n = self.n_agents
        order = np.argsort(self.src, kind="stable")
        targets = self.dst[order]
        off = np.zeros(n + 1, dtype=np.int64)
        np.cumsum(np.bincount(self.src, minlength=n), out=off[1:])
        hops = np.full(n, -1, dtype=np.int64)
        origin = np.full(n, n, dtype=np.int64)
        frontier = np.array(sources, dtype=np.int64)
        hops[frontier] = 0
        origin[frontier] = frontier
        lists = None  # off and targets as lists, for the narrow levels
        d = 0
        while frontier.size:
            d += 1
            if frontier.size < NARROW_LEVEL:
                if lists is None:
                    lists = off.tolist(), targets.tolist()
                frontier = _narrow_level(frontier.tolist(), d, *lists, hops, origin)
                continue
            deg = off[frontier + 1] - off[frontier]
            total = int(deg.sum())
            at = np.repeat(off[frontier] - np.cumsum(deg) + deg, deg) + np.arange(total)
            v, o = targets[at], np.repeat(origin[frontier], deg)
            new = hops[v] < 0
            v, o = v[new], o[new]
            hops[v] = d
            np.minimum.at(origin, v, o)
            frontier = np.unique(v)
        origin[hops < 0] = -1
        return hops, origin

    @cached_property
    def component(self) -> np.ndarray:
        """Weakly connected component of each agent (computed once).

        Union-find over the edges: a component's root is its first member, and the
        components are numbered in that order (as networkx finds them).
        """
        parent = np.arange(self.n_agents, dtype=np.int64)
        unite_nb(parent, np.stack([self.src, self.dst], axis=1))
        return np.unique(roots_nb(parent), return_inverse=True)[1]

    def reach(self, seeds: dict[int, int], n_traditions: int, generation: list) -> np.ndarray:
        """``(K, n)``: whether seeded tradition ``k`` can reach each agent along the graph.

        ``seeds``: ``{demonstrator: its tradition code}``; ``generation``: each agent's hops
        from the nearest demonstrator (``None``: none reaches it).
        """
        out = np.zeros((n_traditions, self.n_agents), dtype=bool)
        if n_traditions == 1:  # one tradition reaches whom some demonstrator reaches
            out[0] = np.array([g is not None and g > 0 for g in generation])
            return out
        n = self.n_agents
        adj = csr_matrix((np.ones(len(self.src)), (self.src, self.dst)), shape=(n, n))
        for j, k in seeds.items():
            out[k, breadth_first_order(adj, j, directed=True, return_predecessors=False)] = True
        out[:, list(seeds)] = False  # a demonstrator is not reached by itself
        return out


def generations(
    network: ObservationGraph, graph: nx.DiGraph, ids: list[str], demos: list[int], protocol: str
) -> tuple[list[int | None], np.ndarray]:
    """Each agent's hops from the nearest demonstrator (``None``: none) and that origin.

    Origins are -1 where none reaches and for demonstrators. The generational protocol
    needs a demonstrator, a graph without cycles and every imitator reached.
    """
    hops, origins = network.hops(demos)
    origins[demos] = -1
    gens: list[int | None] = hops.tolist()
    for i in np.flatnonzero(hops < 0).tolist():
        gens[i] = None
    if protocol == "generational":
        if not demos:
            raise ValueError("the generational protocol needs at least one demonstrator")
        if not nx.is_directed_acyclic_graph(graph):
            cycle = [u for u, _ in nx.find_cycle(graph)]
            raise ValueError(
                "the generational protocol needs a graph without cycles; "
                f"found the cycle {' -> '.join(cycle + cycle[:1])}"
            )
        lost = [a for a, g in zip(ids, gens, strict=True) if g is None]
        if lost:
            raise ValueError(
                "in the generational protocol every imitator needs a path "
                f"from a demonstrator; none reaches {lost[:5]}"
            )
    return gens, origins


def lagged_depths(
    graph: nx.DiGraph, ids: list[str], demos: list[int], generation: list, lag: list[int]
) -> list[int]:
    """First window tick of each agent: the sum of the lags from the nearest demonstrator.

    ``lag[i]``: the ticks agent ``i`` starts after its model. With every lag 1 this is the
    graph distance (``generation``); agents no demonstrator reaches start at 0.
    """
    if all(x <= 1 for x in lag) or not demos:
        return [g or 0 for g in generation]
    index = {a: i for i, a in enumerate(ids)}
    dist = nx.multi_source_dijkstra_path_length(
        graph, [ids[i] for i in demos], weight=lambda u, v, d: lag[index[v]]
    )
    return [int(dist.get(a, 0)) for a in ids]
