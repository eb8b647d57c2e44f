"""Hostile inputs: bounded work, no write through a planted link, no silently wrong data.

Each test is one attack as a user would make it: a few bytes of scenario asking for unbounded
work, links planted in a results folder, a folder this tool did not write, aliased paths,
values that are not data, requests to the view server from another site.
"""

from __future__ import annotations

import functools
import json
import os
from pathlib import Path

import networkx as nx
import pytest

from culture_sim.cli import main as cli

TESTS = Path(__file__).parent
ENV = {**os.environ, "PYTHONPATH": os.pathsep.join([str(TESTS), os.environ.get("PYTHONPATH", "")])}

pytestmark = pytest.mark.timeout(300)

GENERATOR_SCENARIO = """\
name: gen
seed: 3
exposures: 2
population:
  size: 6
  embodiments: [{{lengths: [20, 20, 20]}}]
  demonstrators: [{{node: 0, behaviour: "([10,10,0]^3 [0,10,0]^3)^2"}}]
graph: {{kind: generator, name: {name}, params: {params}, undirected: true}}
output: {{figures: false}}
"""


def _generator_scenario(tmp_path, name, params) -> Path:
    scen = tmp_path / "g.yaml"
    scen.write_text(GENERATOR_SCENARIO.format(name=name, params=json.dumps(params)))
    return scen


# --- bounded work ----------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("name", "params", "field"),
    [
        ("random_powerlaw_tree", {"tries": 1_000_000_000_000}, "tries"),
        ("random_k_out_graph", {"k": 100_000_000, "alpha": 1}, "k"),
        ("random_geometric_graph", {"radius": 0.5, "dim": 100_000_000}, "dim"),
        ("connected_watts_strogatz_graph", {"k": 2, "p": 0.1, "tries": 10**12}, "tries"),
        ("watts_strogatz_graph", {"k": 10**9, "p": 0.1}, "k"),
        ("barabasi_albert_graph", {"m": 10**9}, "m"),
        ("gnm_random_graph", {"m": 10**15}, "m"),
        ("random_regular_graph", {"d": 10**9}, "d"),
        ("circulant_graph", {"offsets": list(range(100))}, "offsets"),
        ("erdos_renyi_graph", {"p": 1e300}, "p"),
        ("scale_free_graph", {"delta_in": 1e300}, "delta_in"),
        ("random_k_out_graph", {"k": 2, "alpha": 1, "self_loops": "yes"}, "self_loops"),
    ],
)
def test_generator_parameters_are_bounded_before_the_work(
    tmp_path, capsys, monkeypatch, name, params, field
):
    @functools.wraps(getattr(nx, name))  # keeps the signature, which names the parameters
    def refuse(*args, **kwargs):
        raise AssertionError("the generator ran before its parameters were checked")

    monkeypatch.setattr(nx, name, refuse)
    assert cli(["validate", str(_generator_scenario(tmp_path, name, params))]) == 2
    err = capsys.readouterr().err
    assert f"graph.params.{field}" in err and "Assertion" not in err
    assert len(err) < 2000  # a long value is shortened, not echoed


@pytest.mark.parametrize(
    ("name", "params"),
    [
        ("random_powerlaw_tree", {"tries": 1000}),
        ("random_k_out_graph", {"k": 3, "alpha": 1.5, "self_loops": False}),
        ("random_geometric_graph", {"radius": 0.9, "dim": 3}),
        ("watts_strogatz_graph", {"k": 2, "p": 0.1}),
        ("circulant_graph", {"offsets": [1, 2]}),
    ],
)
def test_generator_parameters_within_bounds_still_build(tmp_path, capsys, name, params):
    assert cli(["validate", str(_generator_scenario(tmp_path, name, params))]) == 0, (
        capsys.readouterr().err
    )
