"""Real networks in: named nodes, undirected generators, imitators that watch nobody."""

from __future__ import annotations

import networkx as nx
import pytest

from culture_sim.scenario import ScenarioError, load_scenario
from culture_sim.scenario.parts import build_parts
from culture_sim.scenario.runs import expand_runs
from culture_sim.scenario.schema import Scenario


def _parts(data: dict, tmp_path=None):
    sc = Scenario.model_validate(data)
    spec = expand_runs(sc)[0]
    return build_parts(Scenario.model_validate(spec.scenario), spec.seed)


def _population(**extra):
    return {
        "name": "x",
        "population": {
            "embodiments": [{"lengths": [20, 20, 20]}],
            "demonstrators": [{"node": "Medici", "behaviour": "paper.c"}],
            **extra,
        },
        "alice": {"metric": {"action": 1}},
    }


def test_a_graph_file_with_named_nodes_gives_its_agents_in_file_order(tmp_path):
    g = nx.florentine_families_graph()
    path = tmp_path / "florentine.graphml"
    nx.write_graphml(g, path)
    data = _population()
    data["graph"] = {"kind": "file", "path": str(path)}
    parts = _parts(data)
    assert [s.id for s in parts.specs] == list(g.nodes)  # file order, names as ids
    demo = [s.id for s in parts.specs if s.is_demonstrator]
    assert demo == ["Medici"]
    assert parts.graph.number_of_edges() == 2 * g.number_of_edges()  # mutual observation
    # by position in file order, too
    data["population"]["demonstrators"] = [{"node": 2, "behaviour": "paper.c"}]
    assert [s.id for s in _parts(data).specs if s.is_demonstrator] == [list(g.nodes)[2]]


def test_an_edge_list_with_names_and_a_wrong_size(tmp_path):
    path = tmp_path / "names.txt"
    path.write_text("Valjean Javert\nJavert Fantine\nFantine Valjean\n")
    data = _population(size=3)
    data["population"]["demonstrators"] = [{"node": "Valjean", "behaviour": "paper.c"}]
    data["graph"] = {"kind": "file", "path": str(path), "undirected": True}
    assert [s.id for s in _parts(data).specs] == ["Valjean", "Javert", "Fantine"]
    data["population"]["size"] = 4
    with pytest.raises(ScenarioError, match="population.size"):
        _parts(data)
    data["population"]["size"] = 3
    data["population"]["demonstrators"] = [{"node": "Cosette", "behaviour": "paper.c"}]
    with pytest.raises(ScenarioError, match=r"demonstrators\[0\].node"):
        _parts(data)


def test_numbered_files_keep_their_numbering(tmp_path):
    path = tmp_path / "k.txt"
    path.write_text("2 0\n0 1\n1 2\n")
    data = _population()
    data["population"]["demonstrators"] = [{"node": 0, "behaviour": "paper.c"}]
    data["graph"] = {"kind": "file", "path": str(path)}
    parts = _parts(data)
    assert [s.id for s in parts.specs] == ["0", "1", "2"]
    assert sorted(parts.graph.edges) == [("0", "1"), ("1", "2"), ("2", "0")]


def test_size_is_needed_without_a_file():
    data = _population()
    data["population"]["demonstrators"] = []
    with pytest.raises(Exception, match="population.size"):
        Scenario.model_validate(data)


def _scale_free(**graph):
    return {
        "name": "sf",
        "seed": 3,
        "population": {
            "size": 30,
            "embodiments": [{"lengths": [20, 20, 20]}],
            "demonstrators": [{"node": 0, "behaviour": "paper.c"}],
        },
        "graph": {"kind": "generator", "name": "scale_free_graph", "seed": 1, **graph},
        "alice": {"metric": {"action": 1}},
    }


def test_a_directed_generator_leaves_imitators_watching_nobody():
    with pytest.raises(ScenarioError, match="observes nobody"):
        _parts(_scale_free())


def test_undirected_generators_observe_both_ways():
    parts = _parts(_scale_free(undirected=True))
    g = parts.graph
    assert all(g.has_edge(v, u) for u, v in g.edges)
    assert all(g.in_degree(s.id) > 0 for s in parts.specs if not s.is_demonstrator)


def test_imitators_watching_nobody_can_be_dropped():
    data = _scale_free()
    data["isolated_imitators"] = "drop"
    parts = _parts(data)
    assert 0 < len(parts.specs) < 30
    assert "0" in [s.id for s in parts.specs]  # demonstrators stay
    assert all(parts.graph.in_degree(s.id) > 0 for s in parts.specs if not s.is_demonstrator)
    assert set(parts.graph.nodes) == {s.id for s in parts.specs}


def test_the_karate_club_ships_with_the_studies():
    sc = load_scenario("scenarios/studies/karate_two_traditions.yaml")
    spec = expand_runs(sc)[0]
    parts = build_parts(Scenario.model_validate(spec.scenario), spec.seed)
    assert len(parts.specs) == 34 and parts.graph.number_of_edges() == 2 * 78
    assert [s.id for s in parts.specs if s.is_demonstrator] == ["0", "33"]
