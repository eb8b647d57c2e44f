"""The scenario layer: schema defaults, loading safety, graphs, populations, seeds, runs."""

from __future__ import annotations

import copy
import json
import pickle
from pathlib import Path

import networkx as nx
import numpy as np
import pytest
import yaml

from culture_sim.model.model import EXPOSURE_COLUMNS
from culture_sim.scenario.build import RUN_FIELDS, build_model, execute_run
from culture_sim.scenario.errors import ScenarioError
from culture_sim.scenario.graphs import build_graph
from culture_sim.scenario.load import load_scenario
from culture_sim.scenario.parts import build_parts
from culture_sim.scenario.paths import parse_path
from culture_sim.scenario.runs import RunSpec, derive_seed, expand_runs
from culture_sim.scenario.schema import Scenario

ROOT = Path(__file__).resolve().parents[1]

BASE = {
    "name": "t",
    "seed": 5,
    "exposures": 3,
    "agents": [
        {"id": "m", "lengths": [20, 20, 20], "behaviour": "([10,10,0]^3 [0,10,0]^3)^2"},
        {"id": "i", "lengths": [30, 30]},
        {"id": "j", "lengths": [20, 20, 20], "alice": {"proposals": 2}},
    ],
}


def write(tmp_path: Path, data, name: str = "s.yaml") -> Path:
    p = tmp_path / name
    p.write_text(data if isinstance(data, str) else yaml.safe_dump(data))
    return p


def with_(**changes) -> dict:
    d = copy.deepcopy(BASE)
    d.update(changes)
    return d


# --- schema and defaults ----------------------------------------------------------------------
def test_defaults_are_filled_in_and_visible(tmp_path):
    s = load_scenario(write(tmp_path, BASE))
    r = s.resolved()
    assert r["graph"] == {"kind": "chain"}
    assert r["alice"] == {
        "metric": {"action": 1.0, "state": 0.0, "effect": 0.0},
        "looseness": 0.1,
        "proprioception": False,
        "synchronize": True,
        "proposals": 1,
        "generator": "random",
        "correspondence": "clamp",
        "history": 0,
        "granularity": 1,
    }
    assert r["protocol"] == "concurrent" and r["replicates"] == 1
    assert r["ticks_per_exposure"] == 72 and r["output"]["ticks"] is False


def test_json_schema_accepts_the_examples_and_forbids_unknown_keys():
    jsonschema = pytest.importorskip("jsonschema")
    from culture_sim.scenario.schema import json_schema

    schema = json_schema()
    assert schema["additionalProperties"] is False
    for f in sorted((ROOT / "scenarios").glob("*.yaml")):
        jsonschema.validate(yaml.safe_load(f.read_text()), schema)
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(with_(bogus=1), schema)


def test_every_example_scenario_loads_and_the_embedded_default_is_the_chain():
    for f in sorted((ROOT / "scenarios").glob("*.yaml")):
        assert len(expand_runs(load_scenario(f))) >= 1
    embedded = load_scenario("embedded:quickstart")
    chain = load_scenario(ROOT / "scenarios" / "chain.yaml")
    assert embedded.resolved() == chain.resolved()
    assert embedded.protocol == "generational"
    assert [a.lengths for a in embedded.agents] == [[20, 20, 20], [30, 30], [20, 20, 20]]


# --- bad input: every case names the file, the field path and what was expected -------------
BAD = [
    ("unknown key", lambda d: d.update(colour="red"), "colour", "unknown key"),
    (
        "unknown nested key",
        lambda d: d.update(alice={"loosenes": 0.1}),
        "alice.loosenes",
        "looseness",
    ),
    ("wrong type", lambda d: d.update(exposures="ten"), "exposures", "integer"),
    (
        "wrong type in a list",
        lambda d: d["agents"][1].update(lengths=[30, "x"]),
        "agents[1].lengths[1]",
        "number",
    ),
    (
        "negative length",
        lambda d: d["agents"][2].update(lengths=[20, -1, 20]),
        "agents[2].lengths[1]",
        "greater than 0",
    ),
    (
        "empty lengths",
        lambda d: d["agents"][2].update(lengths=[]),
        "agents[2].lengths",
        "at least 1",
    ),
    (
        "action joint count",
        lambda d: d["agents"][0].update(behaviour="[10,0]^4"),
        "agents[0].behaviour",
        "3 joint changes",
    ),
    (
        "action values",
        lambda d: d["agents"][0].update(behaviour="[10,0,0] [0,20,0]"),
        "agents[0].behaviour",
        "{-10, 0, 10}",
    ),
    (
        "malformed behaviour",
        lambda d: d["agents"][0].update(behaviour="[10,0,0]^3 ([0,1"),
        "agents[0].behaviour",
        "character",
    ),
    (
        "unknown named pattern",
        lambda d: d["agents"][0].update(behaviour="paper.z"),
        "agents[0].behaviour",
        "paper.a",
    ),
    (
        "oversized behaviour expansion",
        lambda d: d["agents"][0].update(behaviour="(([10,0,0]^1000)^1000)^1000"),
        "agents[0].behaviour",
        "at most",
    ),
    (
        "oversized behaviour string",
        lambda d: d["agents"][0].update(behaviour="[10,0,0] " * 3000),
        "agents[0].behaviour",
        "at most 10000 characters",
    ),
    (
        "edge naming an unknown agent",
        lambda d: d.update(graph={"kind": "edges", "edges": [["m", "i"], ["i", "ghost"]]}),
        "graph.edges[1][1]",
        "an agent id",
    ),
    ("duplicate agent ids", lambda d: d["agents"][2].update(id="i"), "agents[2].id", "unique"),
    (
        "generational on a cycle",
        lambda d: d.update(
            protocol="generational",
            graph={"kind": "edges", "edges": [["m", "i"], ["i", "j"], ["j", "i"]]},
        ),
        "graph",
        "without cycles",
    ),
    (
        "generational unreachable imitator",
        lambda d: (
            d.update(
                protocol="generational", graph={"kind": "edges", "edges": [["m", "i"], ["i", "j"]]}
            ),
            d["agents"].append({"id": "k", "lengths": [20, 20]}),
        ),
        "graph",
        "a path from a demonstrator to imitator 'k'",
    ),
    (
        "generational unreachable cycle",
        lambda d: (
            d.update(
                protocol="generational",
                graph={"kind": "edges", "edges": [["m", "i"], ["i", "j"], ["k", "l"], ["l", "k"]]},
            ),
            d["agents"].extend([{"id": "k", "lengths": [20, 20]}, {"id": "l", "lengths": [9]}]),
        ),
        "graph",
        "the cycle k -> l -> k",
    ),
    (
        "imitator with no in-edge",
        lambda d: d.update(graph={"kind": "edges", "edges": [["m", "i"]]}),
        "graph",
        "in-edge for imitator 'j'",
    ),
    (
        "unknown networkx generator",
        lambda d: d.update(graph={"kind": "generator", "name": "os.system"}),
        "graph.name",
        "allow-list",
    ),
    (
        "unknown generator parameter",
        lambda d: d.update(
            graph={
                "kind": "generator",
                "name": "watts_strogatz_graph",
                "params": {"k": 2, "p": 0.1, "beta": 1},
            }
        ),
        "graph.params.beta",
        "a parameter of watts_strogatz_graph",
    ),
    (
        "missing graph file",
        lambda d: d.update(graph={"kind": "file", "path": "nope.graphml"}),
        "graph.path",
        "an existing",
    ),
    ("unknown graph kind", lambda d: d.update(graph={"kind": "tree"}), "graph", "chain, ring"),
    (
        "sweep path that does not exist",
        lambda d: d.update(sweep={"alice.loosenes": [0.1]}),
        'sweep["alice.loosenes"]',
        "an existing scenario path",
    ),
    (
        "sweep value out of range",
        lambda d: d.update(sweep={"alice.looseness": [0.1, 3]}),
        'sweep["alice.looseness"][1]',
        "less than or equal to 1",
    ),
    (
        "sweep index out of range",
        lambda d: d.update(sweep={"agents[7].lengths": [[1]]}),
        'sweep["agents[7].lengths"]',
        "index below 3",
    ),
    (
        "agents and population",
        lambda d: d.update(population={"size": 3, "embodiments": [{"lengths": [10]}]}),
        "",
        "not both",
    ),
    (
        "schedule changing the joint count",
        lambda d: d["agents"][1].update(embodiment_schedule=[{"exposure": 1, "lengths": [9]}]),
        "agents[1].embodiment_schedule[0].lengths",
        "2 segment lengths",
    ),
    (
        "schedule reaching zero",
        lambda d: d["agents"][1].update(embodiment_schedule={"every": 1, "add": -15}),
        "agents[1].embodiment_schedule",
        "stay > 0",
    ),
    (
        "demonstrator node out of range",
        lambda d: (
            d.pop("agents"),
            d.update(
                population={
                    "size": 4,
                    "embodiments": [{"lengths": [20, 20, 20]}],
                    "demonstrators": [{"node": 9, "behaviour": "paper.c"}],
                }
            ),
        ),
        "population.demonstrators[0].node",
        "below the population size 4",
    ),
    (
        "unknown generating mechanism",
        lambda d: d.update(alice={"generator": "oracle"}),
        "alice.generator",
        "exhaustive",
    ),
    ("bad name", lambda d: d.update(name="my scenario!"), "name", "pattern"),
]


@pytest.mark.parametrize("label,change,path,expected", BAD, ids=[b[0] for b in BAD])
def test_bad_input_names_file_path_and_expectation(tmp_path, label, change, path, expected):
    d = copy.deepcopy(BASE)
    change(d)
    f = write(tmp_path, d, "bad.yaml")
    with pytest.raises(ScenarioError) as info:
        load_scenario(f)
    err = info.value
    assert err.file == str(f)
    assert err.path == path, str(err)
    message = str(err)
    assert str(f) in message and "expected" in message
    assert expected in message, message


def test_yaml_that_is_not_a_mapping(tmp_path):
    for text, got in (("- 1\n- 2\n", "a list"), ("just text\n", "a str"), ("", "empty")):
        with pytest.raises(ScenarioError, match="expected a YAML mapping") as info:
            load_scenario(write(tmp_path, text))
        assert got in str(info.value)


def test_python_object_tags_are_refused_and_not_run(tmp_path):
    marker = tmp_path / "ran"
    text = f'name: !!python/object/apply:os.system ["touch {marker}"]\n'
    with pytest.raises(ScenarioError, match="no tags that build Python objects") as info:
        load_scenario(write(tmp_path, text))
    assert "line 1" in info.value.path
    assert not marker.exists()
    with pytest.raises(ScenarioError, match="python/name"):
        load_scenario(write(tmp_path, "name: !!python/name:os.system\n"))


def test_alias_bomb_is_refused(tmp_path):
    lines = ['a0: &a0 ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]']
    for k in range(1, 9):
        refs = ",".join([f"*a{k - 1}"] * 9)
        lines.append(f"a{k}: &a{k} [{refs}]")
    with pytest.raises(ScenarioError, match="alias bomb"):
        load_scenario(write(tmp_path, "\n".join(lines) + "\n"))


def test_modest_aliases_are_fine(tmp_path):
    text = (
        "name: ok\nagents:\n  - {id: m, lengths: &L [20, 20, 20], behaviour: paper.c}\n"
        "  - {id: i, lengths: *L}\n"
    )
    s = load_scenario(write(tmp_path, text))
    assert s.agents[1].lengths == [20, 20, 20]


def test_file_that_is_not_utf8(tmp_path):
    p = tmp_path / "latin1.yaml"
    p.write_bytes("name: caf\xe9\n".encode("latin-1"))
    with pytest.raises(ScenarioError, match="UTF-8") as info:
        load_scenario(p)
    assert "0xe9" in str(info.value) and str(p) in str(info.value)


def test_duplicate_yaml_keys_are_refused(tmp_path):
    with pytest.raises(ScenarioError, match="'seed' is repeated"):
        load_scenario(write(tmp_path, "name: a\nseed: 1\nseed: 2\n"))


def test_missing_file(tmp_path):
    with pytest.raises(ScenarioError, match="an existing scenario file"):
        load_scenario(tmp_path / "nope.yaml")


# --- overrides and paths ------------------------------------------------------------------------
def test_parse_path_forms():
    assert parse_path("agents[2].alice.proposals") == ["agents", 2, "alice", "proposals"]
    assert parse_path("agents.2.lengths[0]") == ["agents", 2, "lengths", 0]
    assert parse_path("sweep.alice.looseness") == ["sweep", "alice.looseness"]


def test_overrides_apply_before_validation(tmp_path):
    f = write(tmp_path, BASE)
    s = load_scenario(
        f,
        [
            "alice.looseness=0.25",
            "agents[1].lengths=[10, 10]",
            "graph={kind: ring}",
            "agents.2.alice.proposals=4",
        ],
    )
    assert s.alice.looseness == 0.25
    assert s.agents[1].lengths == [10, 10]
    assert s.graph.kind == "ring"
    assert s.agents[2].alice.proposals == 4
    with pytest.raises(ScenarioError, match=r"set by --set alice.looseness=abc"):
        load_scenario(f, ["alice.looseness=abc"])
    with pytest.raises(ScenarioError, match="an existing scenario path"):
        load_scenario(f, ["alice.bogus=1"])
    with pytest.raises(ScenarioError, match="PATH=VALUE"):
        load_scenario(f, ["alice.looseness"])


# --- graphs -------------------------------------------------------------------------------------
IDS = ["a", "b", "c", "d"]


def edges(block, ids=IDS, seed=0):
    return sorted(build_graph(block, ids, seed).edges)


def test_graph_kinds():
    assert edges({"kind": "chain"}) == [("a", "b"), ("b", "c"), ("c", "d")]
    assert edges({"kind": "ring"}) == [("a", "b"), ("b", "c"), ("c", "d"), ("d", "a")]
    assert edges({"kind": "star"}) == [("a", "b"), ("a", "c"), ("a", "d")]
    assert edges({"kind": "star", "center": "c"}) == [("c", "a"), ("c", "b"), ("c", "d")]
    assert len(edges({"kind": "complete"})) == 12
    assert edges({"kind": "edges", "edges": [["a", "c"], ["c", "d", 2.5]]}) == [
        ("a", "c"),
        ("c", "d"),
    ]
    assert build_graph({"kind": "edges", "edges": [["a", "c", 2.5]]}, IDS).edges["a", "c"] == {
        "weight": 2.5
    }
    assert edges({"kind": "edges", "edges": [["a", "b"]], "undirected": True}) == [
        ("a", "b"),
        ("b", "a"),
    ]


def test_undirected_generator_means_mutual_observation():
    g = build_graph({"kind": "generator", "name": "path_graph"}, IDS)
    assert sorted(g.edges) == [
        ("a", "b"),
        ("b", "a"),
        ("b", "c"),
        ("c", "b"),
        ("c", "d"),
        ("d", "c"),
    ]
    ws = build_graph(
        {"kind": "generator", "name": "watts_strogatz_graph", "params": {"k": 4, "p": 0.2}},
        [str(i) for i in range(30)],
        seed=1,
    )
    assert ws.number_of_edges() == 2 * 30 * 4 // 2  # k/2 * n undirected edges, both ways
    assert all(ws.has_edge(v, u) for u, v in ws.edges)


def test_random_generator_seeding():
    ids = [str(i) for i in range(40)]
    block = {"kind": "generator", "name": "erdos_renyi_graph", "params": {"p": 0.2}}
    g1, g2, g3 = (build_graph(block, ids, s) for s in (1, 1, 2))
    assert sorted(g1.edges) == sorted(g2.edges) != sorted(g3.edges)
    fixed = dict(block, seed=9)
    assert sorted(build_graph(fixed, ids, 1).edges) == sorted(build_graph(fixed, ids, 2).edges)


def test_graph_files(tmp_path):
    el = tmp_path / "g.txt"
    el.write_text("# u v weight: v observes u\na b\nb c 3\n\n")
    assert edges({"kind": "file", "path": str(el)}, ["a", "b", "c"]) == [("a", "b"), ("b", "c")]
    assert (
        build_graph({"kind": "file", "path": str(el)}, ["a", "b", "c"]).edges["b", "c"]["weight"]
        == 3.0
    )
    g = nx.DiGraph([("c", "a")])
    gm = tmp_path / "g.graphml"
    nx.write_graphml(g, gm)
    assert edges({"kind": "file", "path": str(gm)}, ["a", "b", "c"]) == [("c", "a")]
    nx.write_graphml(nx.Graph([("c", "a")]), gm)
    assert edges({"kind": "file", "path": str(gm)}, ["a", "b", "c"]) == [("a", "c"), ("c", "a")]
    el.write_text("a zz\n")
    # the node is located, not quoted: a file's content is never repeated in a message
    with pytest.raises(ScenarioError, match="other node name.*at line 1"):
        build_graph({"kind": "file", "path": str(el)}, ["a", "b"])


def test_relative_graph_file_is_found_next_to_the_scenario(tmp_path):
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "edges.txt").write_text("m i\ni j\n")
    d = with_(graph={"kind": "file", "path": "edges.txt"})
    s = load_scenario(write(tmp_path / "sub", d))
    spec = expand_runs(s)[0]
    assert Path(spec.scenario["graph"]["path"]).is_absolute()
    assert sorted(build_model(spec).graph.edges) == [("i", "j"), ("m", "i")]


# --- populations ------------------------------------------------------------------------------
def population(**pop):
    block = {
        "size": 10,
        "embodiments": [
            {"lengths": [20, 20, 20], "share": 0.7},
            {"lengths": [10, 10, 10, 10, 10], "share": 0.3},
        ],
        "demonstrators": [{"node": 0, "behaviour": "paper.c", "lengths": [20, 20, 20]}],
    }
    block.update(pop)
    return {"name": "pop", "population": block, "graph": {"kind": "ring"}}


def test_population_shares_and_layouts():
    sc = Scenario.model_validate(population(assign="blocks"))
    parts = build_parts(sc, seed=1)
    joints = [len(s.lengths) for s in parts.specs]
    assert [s.id for s in parts.specs] == [str(i) for i in range(10)]
    assert joints == [3] * 7 + [5] * 3
    assert parts.specs[0].is_demonstrator and not parts.specs[1].is_demonstrator
    alt = build_parts(
        Scenario.model_validate(
            population(assign="alternate", embodiments=[{"lengths": [10]}, {"lengths": [10, 10]}])
        ),
        1,
    )
    assert [len(s.lengths) for s in alt.specs][1:] == [2, 1, 2, 1, 2, 1, 2, 1, 2]
    rnd = [
        [
            len(s.lengths)
            for s in build_parts(Scenario.model_validate(population(assign="random")), seed).specs
        ]
        for seed in range(6)
    ]
    # node 0 demonstrates with its own 3-joint lengths; the other 9 nodes hold the rest of
    # the 7/3 layout, so they have 2 or 3 five-joint arms depending on where node 0 fell
    assert all(r[0] == 3 and r[1:].count(5) in (2, 3) for r in rnd)
    assert len({tuple(r) for r in rnd}) > 1  # layouts differ between runs


def test_largest_remainder_counts():
    from culture_sim.scenario.population import largest_remainder

    assert largest_remainder(10, [1, 1, 1]) == [4, 3, 3]
    assert largest_remainder(7, [0.5, 0.5]) == [4, 3]
    assert largest_remainder(1000, [0.5, 0.5]) == [500, 500]


def test_population_demonstrator_keeps_its_node_embodiment_without_lengths():
    block = population(assign="blocks")
    block["population"]["demonstrators"] = [{"node": 9, "behaviour": "[10,0,0,0,10]^4"}]
    block["population"]["size"] = 10
    parts = build_parts(Scenario.model_validate(block), 0)
    assert parts.specs[9].lengths == (10.0,) * 5 and parts.specs[9].is_demonstrator


# --- alice overrides and schedules ---------------------------------------------------------------
def test_per_agent_alice_overrides_keys():
    d = with_(alice={"looseness": 0.2, "metric": {"action": 1, "state": 1}})
    d["agents"][2]["alice"] = {"proposals": 3, "metric": {"effect": 1}}
    parts = build_parts(Scenario.model_validate(d), 0)
    i, j = parts.specs[1].alice, parts.specs[2].alice
    assert (i.looseness, i.proposals, i.metric.action, i.metric.state) == (0.2, 1, 0.5, 0.5)
    assert (j.looseness, j.proposals) == (0.2, 3)
    assert (j.metric.action, j.metric.effect) == (0.0, 1.0)  # metric replaced as a whole


def lengths_seen(schedule_block, initial, exposures):
    d = with_(exposures=exposures)
    d["agents"][2] = {"id": "j", "lengths": initial, "embodiment_schedule": schedule_block}
    spec = build_parts(Scenario.model_validate(d), 0).specs[2]
    return [spec.schedule.lengths_at(e, spec.lengths)[0] for e in range(exposures)]


def test_growth_schedule_of_the_paper():
    # §7.4: [10,10,10], +1 per segment every 2 exposures up to [20,20,20]
    got = lengths_seen({"every": 2, "add": 1, "until": [20, 20, 20]}, [10, 10, 10], 24)
    assert got == [
        10,
        10,
        11,
        11,
        12,
        12,
        13,
        13,
        14,
        14,
        15,
        15,
        16,
        16,
        17,
        17,
        18,
        18,
        19,
        19,
        20,
        20,
        20,
        20,
    ]


def test_shrink_then_regrow_needs_a_then_rule():
    # §7.4: 20 exposures at [20,20,20], then -1 per exposure down to [10,10,10], then back up
    block = {
        "every": 1,
        "add": -1,
        "start": 20,
        "until": [10, 10, 10],
        "then": {"every": 1, "add": 1, "until": [20, 20, 20]},
    }
    got = lengths_seen(block, [20, 20, 20], 45)
    assert got[:20] == [20] * 20
    assert got[20:30] == [19, 18, 17, 16, 15, 14, 13, 12, 11, 10]
    assert got[30:40] == [11, 12, 13, 14, 15, 16, 17, 18, 19, 20]
    assert got[40:] == [20] * 5


def test_schedule_add_must_move_towards_until(tmp_path):
    d = copy.deepcopy(BASE)
    d["agents"][1]["embodiment_schedule"] = {"every": 1, "add": 1, "until": [10, 10]}
    with pytest.raises(ScenarioError, match="towards until") as info:
        load_scenario(write(tmp_path, d))
    assert info.value.path == "agents[1].embodiment_schedule.add"


def test_explicit_schedule_list():
    got = lengths_seen(
        [{"exposure": 2, "lengths": [15, 15, 15]}, {"exposure": 4, "lengths": [12, 12, 12]}],
        [20, 20, 20],
        6,
    )
    assert got == [20, 20, 15, 15, 12, 12]


# --- runs and seeds ---------------------------------------------------------------------------
def sweep_scenario(tmp_path, sweep, replicates=2, name="s.yaml"):
    return load_scenario(write(tmp_path, with_(sweep=sweep, replicates=replicates), name))


def test_grid_order_and_run_ids(tmp_path):
    s = sweep_scenario(tmp_path, {"alice.looseness": [0.0, 0.1], "alice.proposals": [1, 2, 3]})
    runs = expand_runs(s)
    assert [r.run_id for r in runs] == list(range(12))
    assert [r.replicate for r in runs] == [0, 1] * 6
    assert [tuple(r.point.values()) for r in runs[::2]] == [
        (0.0, 1),
        (0.0, 2),
        (0.0, 3),
        (0.1, 1),
        (0.1, 2),
        (0.1, 3),
    ]
    assert list(runs[0].point) == ["alice.looseness", "alice.proposals"]
    assert runs[4].scenario["alice"]["proposals"] == 3
    assert runs[4].scenario["alice"]["looseness"] == 0.0
    assert runs[4].scenario["sweep"] == {}
    assert len({r.seed for r in runs}) == 12


def test_seeds_stable_when_adding_replicates_or_sweep_values(tmp_path):
    def seeds(sweep, reps, name):
        return {
            (tuple(r.point.items()), r.replicate): r.seed
            for r in expand_runs(sweep_scenario(tmp_path, sweep, reps, name))
        }

    base = seeds({"alice.looseness": [0.0, 0.1]}, 2, "a.yaml")
    more_reps = seeds({"alice.looseness": [0.0, 0.1]}, 3, "b.yaml")
    more_vals = seeds({"alice.looseness": [0.2, 0.0, 0.1]}, 2, "c.yaml")
    assert all(more_reps[k] == v for k, v in base.items())
    assert all(more_vals[k] == v for k, v in base.items())
    # reordering the axes changes run ids, not seeds
    two = seeds({"alice.looseness": [0.0], "alice.proposals": [1, 2]}, 1, "d.yaml")
    swapped = seeds({"alice.proposals": [1, 2], "alice.looseness": [0.0]}, 1, "e.yaml")
    assert sorted(two.values()) == sorted(swapped.values())


def test_seed_is_the_seedsequence_derivation():
    from culture_sim.scenario.runs import point_key

    ss = np.random.SeedSequence(7, spawn_key=(*point_key({}), 3))
    assert derive_seed(7, {}, 3) == int(ss.generate_state(1, np.uint64)[0]) >> 1
    assert derive_seed(7, {}, 3) != derive_seed(8, {}, 3)
    assert 0 <= derive_seed(7, {"a": 1}, 0) < 2**63


def test_runspec_is_small_and_picklable(tmp_path):
    spec = expand_runs(sweep_scenario(tmp_path, {"alice.looseness": [0.0, 0.1]}))[3]
    assert isinstance(spec, RunSpec)
    clone = pickle.loads(pickle.dumps(spec))
    assert clone == spec
    assert len(pickle.dumps(spec)) < 5000
    json.dumps(spec.scenario)  # plain data


def test_execute_run_records(tmp_path):
    s = load_scenario(write(tmp_path, with_(output={"ticks": True})))
    spec = expand_runs(s)[0]
    rec = execute_run(spec)
    assert all(list(row) == EXPOSURE_COLUMNS for row in rec.exposures)
    # concurrent: every agent (demonstrator included) records each of the 3 exposures
    assert len(rec.exposures) == 3 * 3
    assert sorted({r["agent"] for r in rec.exposures}) == ["i", "j", "m"]
    assert list(rec.run) == RUN_FIELDS
    assert rec.run["n_agents"] == 3 and rec.run["n_edges"] == 2
    assert {r["role"] for r in rec.exposures if r["agent"] == "m"} == {"demonstrator"}
    assert {r["lengths"] for r in rec.exposures if r["agent"] == "i"} == {"30|30"}
    assert all(
        type(v) in (int, float, str, type(None), bool)
        for row in rec.exposures
        for v in row.values()
    )
    # ticks: 12 actions per exposure, each agent, each exposure
    assert set(rec.ticks[0]) >= {
        "agent",
        "exposure",
        "tick",
        "action",
        "state",
        "tip_x",
        "tip_y",
        "error",
    }
    assert sum(1 for t in rec.ticks if t["agent"] == "i") == 3 * 12
    again = execute_run(pickle.loads(pickle.dumps(spec)))
    assert again.exposures == rec.exposures and again.ticks == rec.ticks


def test_the_runs_of_a_point_give_the_records_of_models_built_for_each(tmp_path):
    """execute_run validates a point's scenario once and builds its agents and graph once
    when the seed does not lay them out: every run still records what a model built for it
    alone records, also where the seed lays out the population and graph."""
    from culture_sim.scenario.build import run_records

    fixed = with_(replicates=3)
    laid_out = with_(
        agents=None,
        replicates=3,
        population={
            "size": 6,
            "embodiments": [{"lengths": [20, 20, 20]}, {"lengths": [20, 20]}],
            "assign": "random",
            "demonstrators": [{"node": 0, "behaviour": "paper.c", "lengths": [20, 20, 20]}],
        },
        graph={"kind": "generator", "name": "watts_strogatz_graph", "params": {"k": 2, "p": 0.5}},
    )
    for data in (fixed, laid_out):
        runs = expand_runs(load_scenario(write(tmp_path, data)))
        got = [execute_run(spec) for spec in runs]
        want = [run_records(build_model(spec, collect=False).run()) for spec in runs]
        assert [g.exposures for g in got] == [w.exposures for w in want]
        assert [g.run for g in got] == [w.run for w in want]
    lengths = [{r["agent"]: r["lengths"] for r in g.exposures} for g in got]
    assert lengths[0] != lengths[1] or lengths[1] != lengths[2]  # laid out anew per run


def test_execute_run_collects_garbage_only_after_a_large_population(tmp_path, monkeypatch):
    """A full collection costs tens of ms in a busy driver: a sweep of small runs (the paper's
    20 runs of one imitator) must not pay it per run; a large population frees its arrays."""
    import gc

    from culture_sim.scenario import build

    calls = []
    monkeypatch.setattr(gc, "collect", lambda *a: calls.append(a) or 0)
    s = load_scenario(write(tmp_path, with_()))
    execute_run(expand_runs(s)[0])
    assert calls == []
    monkeypatch.setattr(build, "COLLECT_FROM_AGENTS", 3)  # the 3 arms count as large now
    execute_run(expand_runs(s)[0])
    assert len(calls) == 1


def test_execute_run_builds_and_runs_with_the_collector_paused(tmp_path, monkeypatch):
    """Automatic cyclic collection walks every object of the process at each allocation
    burst of a build (about a tenth of a 10,000-arm run's CPU): it is off while the model
    is built and run, and back on once the run ends, even when the run fails."""
    import gc

    from culture_sim.scenario import build

    real, seen = build.CultureModel, []

    def spy(*args, fail=False, **kwargs):
        seen.append(("build", gc.isenabled()))
        model = real(*args, **kwargs)
        run = model.run

        def run_spy(**kw):
            seen.append(("run", gc.isenabled()))
            if fail:
                raise RuntimeError("the run failed")
            return run(**kw)

        model.run = run_spy
        return model

    s = load_scenario(write(tmp_path, with_()))
    assert gc.isenabled()
    monkeypatch.setattr(build, "CultureModel", spy)
    execute_run(expand_runs(s)[0])
    assert seen == [("build", False), ("run", False)]
    assert gc.isenabled()
    monkeypatch.setattr(build, "CultureModel", lambda *a, **k: spy(*a, fail=True, **k))
    with pytest.raises(RuntimeError, match="the run failed"):
        execute_run(expand_runs(s)[0])
    assert gc.isenabled()
    gc.disable()  # a caller that turned the collector off keeps it off
    try:
        with pytest.raises(RuntimeError):
            execute_run(expand_runs(s)[0])
        assert not gc.isenabled()
    finally:
        gc.enable()


def test_loading_builds_the_agents_and_graph_with_the_collector_paused(tmp_path, monkeypatch):
    """Checking a scenario builds its agents and graph (at 10,000 arms three full
    collections, about 90 ms, walked every object meanwhile): automatic collection is off
    while they are built, and back on after, also when the scenario is invalid."""
    import gc

    from culture_sim.scenario import parts

    real, seen = parts.build_parts, []

    def spy(*args, **kwargs):
        seen.append(gc.isenabled())
        return real(*args, **kwargs)

    monkeypatch.setattr(parts, "build_parts", spy)
    assert gc.isenabled()
    load_scenario(write(tmp_path, with_()))
    assert seen == [False] and gc.isenabled()
    bad = with_()
    bad["graph"] = {"kind": "edges", "edges": [["m", "nobody"]]}
    with pytest.raises(ScenarioError):
        load_scenario(write(tmp_path, bad))
    assert seen == [False, False] and gc.isenabled()


def test_overlapping_pauses_restore_the_collector_when_the_last_ends():
    """Runs of one process may overlap in threads (a thread pool given as executor): the
    first to end must not turn the collector back on under the other."""
    import gc

    from culture_sim.scenario.collector import paused_collection

    assert gc.isenabled()
    first, second = paused_collection(), paused_collection()
    first.__enter__()
    assert not gc.isenabled()
    second.__enter__()
    first.__exit__(None, None, None)
    assert not gc.isenabled()
    second.__exit__(None, None, None)
    assert gc.isenabled()


def test_generational_records_one_demonstration_exposure_more(tmp_path):
    s = load_scenario(write(tmp_path, with_(protocol="generational")))
    rec = execute_run(expand_runs(s)[0])
    per_agent = {a: sum(1 for r in rec.exposures if r["agent"] == a) for a in "mij"}
    assert per_agent == {"m": 3, "i": 4, "j": 4}
    assert rec.ticks is None


def test_build_model_follows_the_scenario(tmp_path):
    s = load_scenario(write(tmp_path, with_(protocol="generational", exposures=4, step=10)))
    model = build_model(expand_runs(s)[0])
    assert model.protocol == "generational" and model.exposures == 4
    assert [a.name for a in model.arms] == ["m", "i", "j"]
    assert sorted(model.graph.edges) == [("i", "j"), ("m", "i")]
    assert model.specs[2].alice.proposals == 2


def test_model_copy_of_a_loaded_scenario_is_honoured(tmp_path):
    s = sweep_scenario(tmp_path, {"alice.looseness": [0.0, 0.1]}, replicates=2)
    assert len(expand_runs(s)) == 4
    more = s.model_copy(update={"replicates": 3, "exposures": 7})
    runs = expand_runs(more)
    assert len(runs) == 6 and {r.scenario["exposures"] for r in runs} == {7}
    assert len(expand_runs(s)) == 4


def test_fast_engine_with_a_registered_generator_is_refused_at_load(tmp_path, monkeypatch):
    from culture_sim.alice import generators

    monkeypatch.setitem(generators.GENERATORS, "mine", generators.RandomMechanism())
    d = with_(engine="fast", alice={"generator": "mine"})
    with pytest.raises(ScenarioError, match="fast engine") as info:
        load_scenario(write(tmp_path, d))
    assert info.value.path == "engine"
    assert load_scenario(write(tmp_path, with_(engine="reference", alice={"generator": "mine"})))


def test_exponent_without_a_dot_is_a_number(tmp_path):
    # YAML 1.1 would read 1e-1 as a string; a scenario means the number
    text = yaml.safe_dump(BASE) + "alice: {looseness: 1e-1}\n"
    assert load_scenario(write(tmp_path, text)).alice.looseness == 0.1
    assert yaml.safe_load("a: 1e-1") == {"a": "1e-1"}  # PyYAML's own loader is unchanged


def test_a_single_run_is_not_built_again_after_its_check(tmp_path, monkeypatch):
    # load_scenario checks a scenario by building its agents and graph; its one run takes
    # those parts instead of building them again (a second of 10,000 arms), and only once
    from culture_sim.scenario import build, parts

    p = tmp_path / "pop.yaml"
    p.write_text(yaml.safe_dump(population(assign="alternate")))
    calls = []
    real = parts.build_parts
    monkeypatch.setattr(parts, "build_parts", lambda sc, seed: calls.append(seed) or real(sc, seed))
    (spec,) = expand_runs(load_scenario(str(p)))
    assert len(calls) == 1
    first = build.execute_run(spec)
    assert len(calls) == 1
    again = build.execute_run(spec)  # the point's parts kept for its runs: the same rows
    assert len(calls) == 1 and again.exposures == first.exposures and again.run == first.run
    p.write_text(yaml.safe_dump(population(assign="blocks")))
    build.execute_run(expand_runs(load_scenario(str(p)))[0])  # another point: its own parts
    assert len(calls) == 2


def test_a_generators_graph_is_freed_without_the_cyclic_collector():
    """A run pauses the cyclic collector (scenario.collector), so a graph left in a reference
    cycle (networkx's cached views refer back to their graph) would hold its nodes and edges
    until the run ends: the generator's own graph, once relabelled, must not be such garbage."""
    import gc

    from culture_sim.scenario.collector import paused_collection

    ids = [str(k) for k in range(2000)]
    block = {"kind": "generator", "name": "watts_strogatz_graph", "params": {"k": 4, "p": 0.1}}
    gc.collect()
    with paused_collection():
        g = build_graph(block, ids, 1)
        left = gc.collect()  # what reference counting did not free: cyclic garbage
    assert g.number_of_nodes() == 2000
    assert left < 200  # not one (or more) dict per node


def test_a_populations_arms_share_their_embodiments_lengths(monkeypatch):
    # a population of 10^6 arms has a few embodiments: one lengths tuple each, not one per arm
    # (the demonstrators' lengths equal the first embodiment's here)
    monkeypatch.syspath_prepend(str(ROOT))  # the repository's benchmarks package
    from benchmarks.cli import population_scenario

    text = population_scenario(300, [[20, 20, 20], [12, 12, 12, 12, 12]], 3)
    parts = build_parts(Scenario.model_validate(yaml.safe_load(text)), 1)
    assert len(parts.specs) == 300
    assert {s.lengths for s in parts.specs} == {(20.0,) * 3, (12.0,) * 5}
    assert len({id(s.lengths) for s in parts.specs}) == 2


def test_a_batch_run_of_a_large_population_holds_no_graph_while_it_runs(monkeypatch):
    # the model reads its observation graph as arrays when it is built and never again: a
    # batch run of a large population lets go of it before the first tick (networkx's dicts
    # are about 0.75 KB an arm), and it is freed then, without the cyclic collector (paused
    # during a run); a smaller one's parts are kept for the next run of its point
    import weakref

    from culture_sim.scenario import build

    monkeypatch.syspath_prepend(str(ROOT))  # the repository's benchmarks package
    from benchmarks.cli import population_scenario
    from culture_sim.model.model import CultureModel

    refs, alive = [], []
    init, advance = CultureModel.__init__, CultureModel._advance

    def built(self, *args, **kwargs):
        init(self, *args, **kwargs)
        refs.append(weakref.ref(self.graph))

    def advanced(self, *args, **kwargs):
        alive.append(refs[-1]() is not None)
        return advance(self, *args, **kwargs)

    monkeypatch.setattr(CultureModel, "__init__", built)
    monkeypatch.setattr(CultureModel, "_advance", advanced)
    monkeypatch.setattr(build, "KEEP_PARTS_AGENTS", 60)  # the 60 arms count as large now
    text = population_scenario(60, [[20, 20, 20], [12, 12, 12, 12, 12]], 1)
    records = execute_run(expand_runs(Scenario.model_validate(yaml.safe_load(text)))[0])
    assert len(records.exposures) > 0 and len(refs) == 1
    assert alive == [False]
