"""The model's observation graph: taken without a copy when it can be, read as arrays.

What the model derives from the graph (models and weights of each arm, generations, origins,
components, reach) is checked against networkx's own algorithms on random graphs.
"""

import networkx as nx
import numpy as np
import pytest
from held import freed_by_dropping

from culture_sim import CultureModel
from culture_sim.alice import AliceSettings
from culture_sim.model import AgentSpec
from culture_sim.rabit.behaviour import resolve_behaviour

L3 = (20, 20, 20)


def _specs(n, demonstrators, prefix="a"):
    demo = resolve_behaviour("paper.c")
    alice = AliceSettings()
    return [
        AgentSpec(f"{prefix}{k}", L3, demo)
        if k in demonstrators
        else AgentSpec(f"{prefix}{k}", L3, alice=alice)
        for k in range(n)
    ]


def _snapshot(g):
    return (
        list(g.nodes(data=True)),
        [(u, v, dict(d)) for u, v, d in g.edges(data=True)],
        dict(g.graph),
    )


def test_a_graph_over_the_agent_ids_in_their_order_is_taken_as_it_is():
    """No copy of a graph whose nodes are the ids in agent order, without self-loops (what a
    scenario builds): the model holds the same object, and does not change it."""
    specs = _specs(6, {0})
    g = nx.DiGraph()
    g.add_nodes_from(s.id for s in specs)
    g.add_edges_from((f"a{k}", f"a{k + 1}", {"weight": 1.0 + k}) for k in range(5))
    g.nodes["a0"]["prestige"] = 3
    before = _snapshot(g)
    model = CultureModel(specs, g, exposures=2, rng=0)
    assert model.graph is g
    model.run()
    assert _snapshot(g) == before


@pytest.mark.parametrize("case", ["int nodes", "other order", "self-loop", "missing node"])
def test_other_graphs_are_copied_over_the_ids_and_left_as_they_were(case):
    specs = _specs(5, {0}, prefix="" if case == "int nodes" else "a")
    ids = [s.id for s in specs]
    edges = [(ids[k], ids[k + 1]) for k in range(4)]
    g = nx.DiGraph()
    if case == "int nodes":  # named by the ids' numbers
        g.add_nodes_from(range(5))
        g.add_edges_from((int(u), int(v), {"weight": 2.0}) for u, v in edges)
    elif case == "other order":
        g.add_nodes_from(reversed(ids))
        g.add_edges_from(edges)
    elif case == "self-loop":
        g.add_nodes_from(ids)
        g.add_edges_from(edges + [(ids[2], ids[2])])
    else:
        g.add_edges_from(edges[1:] + [(ids[0], ids[2]), (ids[2], ids[1])])
        g.remove_node(ids[1])
        g.add_edge(ids[0], ids[1])
        g.remove_node(ids[4])
        g.add_edge(ids[3], ids[4])
    g.graph["name"] = "user's"
    before = _snapshot(g)
    model = CultureModel(specs, g, exposures=2, rng=0)
    assert model.graph is not g
    assert list(model.graph) == ids
    assert nx.number_of_selfloops(model.graph) == 0
    assert sorted(model.graph.edges(data=True)) == sorted(
        (str(u), str(v), d) for u, v, d in g.edges(data=True) if u != v
    )
    model.run()
    assert _snapshot(g) == before


def _random_graph(rng, n):
    g = nx.gnp_random_graph(
        n, float(rng.uniform(0.02, 0.12)), seed=int(rng.integers(2**31)), directed=True
    )
    g = nx.relabel_nodes(g, {k: f"a{k}" for k in range(n)})
    for u, v in list(g.edges):
        g.edges[u, v]["weight"] = float(rng.choice([1.0, 0.5, 2.0, 3.0]))
    return g


@pytest.mark.parametrize("narrow", [0, 10**9], ids=["levels-in-numpy", "levels-in-python"])
@pytest.mark.parametrize("seed", range(8))
def test_what_the_model_reads_from_the_graph_equals_networkx(seed, narrow, monkeypatch):
    """Models (sorted predecessors) and their weights, generations (hop distances from the
    nearest demonstrator), origins (the first demonstrator in agent order at that distance),
    weakly connected components and the edge count, on random directed graphs with
    unreachable arms and several demonstrators; the graph search's levels all taken in numpy
    or all in Python (``NARROW_LEVEL``)."""
    monkeypatch.setattr("culture_sim.model.graph.NARROW_LEVEL", narrow)
    rng = np.random.default_rng(seed)
    n = int(rng.integers(20, 60))
    demos = set(rng.choice(n, int(rng.integers(1, 5)), replace=False).tolist())
    specs = _specs(n, demos)
    ids = [s.id for s in specs]
    g = _random_graph(rng, n)
    for k in range(n):  # every imitator observes somebody
        if k not in demos and g.in_degree(ids[k]) == 0:
            g.add_edge(ids[int(rng.integers(n))] if k else ids[1], ids[k])
    g.remove_edges_from(list(nx.selfloop_edges(g)))
    for k in range(n):
        if k not in demos and g.in_degree(ids[k]) == 0:
            g.add_edge(ids[(k + 1) % n], ids[k])
    model = CultureModel(specs, g, exposures=1, rng=0)

    index = {a: k for k, a in enumerate(ids)}
    for k, a in enumerate(ids):
        preds = sorted(index[u] for u in g.predecessors(a))
        weights = [g.edges[ids[j], a].get("weight", 1.0) for j in preds]
        assert model.network.models[k].tolist() == preds
        assert model.network.weights[k].tolist() == weights
    dist = nx.multi_source_dijkstra_path_length(g, [ids[j] for j in sorted(demos)], weight=None)
    assert model.generation == [dist.get(a) for a in ids]
    assert all(type(x) is int for x in model.generation if x is not None)
    origins = np.full(n, -1)
    for j in sorted(demos):
        for a, d in nx.single_source_shortest_path_length(g, ids[j]).items():
            if origins[index[a]] < 0 and d == dist.get(a):
                origins[index[a]] = j
    origins[sorted(demos)] = -1
    assert model.pop.origin.tolist() == origins.tolist()
    comps = {frozenset(index[a] for a in c) for c in nx.weakly_connected_components(g)}
    comp = model.network.component
    assert {frozenset(np.flatnonzero(comp == c).tolist()) for c in set(comp.tolist())} == comps
    assert model.result().summary["n_edges"] == g.number_of_edges()


def test_weighted_model_choices_are_each_agents_cumulative_weights():
    """Drawing the models of many agents at once gives each agent's own draw: its cumulative
    edge weights over their sum, the same floats as numpy's sums of its weights alone (sums
    of 8 or more weights are pairwise), whatever the in-degrees (2 to 150 here)."""
    rng = np.random.default_rng(4)
    degrees = [2, 3, 7, 8, 9, 16, 31, 129, 150]
    n = len(degrees) + max(degrees) + 1
    specs = _specs(n, set(range(len(degrees), n)))
    ids = [s.id for s in specs]
    g = nx.DiGraph()
    g.add_nodes_from(ids)
    for k, d in enumerate(degrees):
        for j in rng.choice(np.arange(len(degrees), n), d, replace=False):
            g.add_edge(ids[j], ids[k], weight=float(rng.uniform(0.1, 3.0)))
    model = CultureModel(specs, g, exposures=1, rng=0)
    attention, network = model.attention, model.network
    attention.choose_models(np.arange(len(degrees)))  # makes the cumulative weights
    for k in range(len(degrees)):
        w = np.asarray(network.weights[k])
        cw = attention.cumulative[network.pred_off[k] : network.pred_off[k + 1]]
        assert cw.tobytes() == (np.cumsum(w) / w.sum()).tobytes()
    state = model.rng.bit_generator.state
    each = [attention.choose_model(k) for k in range(len(degrees)) for _ in range(5)]
    model.rng.bit_generator.state = state
    idx = np.repeat(np.arange(len(degrees)), 5)
    assert attention.choose_models(idx).tolist() == each


def test_the_arms_models_are_read_from_the_edge_arrays():
    # each arm's models are a segment of the predecessor array the model holds anyway, not a
    # Python list (and int objects) per arm: at 10^6 arms that was about 0.2 KB an arm
    import tracemalloc

    n = 2000
    specs = _specs(n, {0})
    g = nx.relabel_nodes(nx.watts_strogatz_graph(n, 4, 0.1, seed=1), {k: f"a{k}" for k in range(n)})
    tracemalloc.start()
    model = CultureModel(specs, g.to_directed(), exposures=1, rng=0)
    freed = freed_by_dropping(model.network, "models")
    assert freed / n <= 8  # bytes per arm: at most an offset each


def test_the_edge_weights_are_held_once():
    # the weights by target (what the model's choice reads) and their cumulative sums for
    # the choice; the weights in the graph's edge order were only a step towards them
    n = 300
    specs = _specs(n, {0})
    g = nx.relabel_nodes(nx.watts_strogatz_graph(n, 4, 0.1, seed=2), {k: f"a{k}" for k in range(n)})
    model = CultureModel(specs, g.to_directed(), exposures=1, rng=0)
    model.run()
    m = model.network.n_edges
    parts = {"model": model, **{k: v for k, v in vars(model).items() if hasattr(v, "__dict__")}}
    floats = [
        f"{name}.{k}"
        for name, part in parts.items()
        for k, v in vars(part).items()
        if isinstance(v, np.ndarray) and v.dtype.kind == "f" and v.shape == (m,)
    ]
    assert sorted(floats) == ["attention.cumulative", "network.pred_w"]
