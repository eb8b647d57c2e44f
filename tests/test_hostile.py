"""Hostile inputs: bounded work, no write through a planted link, no silently wrong data.

Each test is one attack as a user would make it: a few bytes of scenario asking for unbounded
work, links planted in a results folder, a folder this tool did not write, aliased paths,
values that are not data, requests to the view server from another site.
"""

from __future__ import annotations

import functools
import json
import os
import resource
import shutil
import subprocess
import sys
from pathlib import Path

import networkx as nx
import numpy as np
import pytest
from batch_fake import small_scenario

from culture_sim.cli import main as cli
from culture_sim.scenario.limits import GRAPH_LINE_BYTES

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


FILE_SCENARIO = """\
name: file
exposures: 2
population:
  embodiments: [{lengths: [20, 20, 20]}]
  demonstrators: [{node: 0, behaviour: "([10,10,0]^3 [0,10,0]^3)^2"}]
graph: {kind: file, path: g.txt, undirected: true}
output: {figures: false}
"""


def _refuse(*args, **kwargs):
    raise AssertionError("the work began before its bounds were checked")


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


def _limited(args, *, gb: float = 2.0, **kw) -> subprocess.CompletedProcess:
    """``culture-sim ARGS`` in a process whose address space is capped at ``gb`` GiB."""

    def cap():
        limit = int(gb * 2**30)
        resource.setrlimit(resource.RLIMIT_AS, (limit, limit))

    return subprocess.run(
        [sys.executable, "-m", "culture_sim", *map(str, args)],
        env=ENV,
        capture_output=True,
        text=True,
        timeout=240,
        preexec_fn=cap,
        **kw,
    )


def test_scheduler_file_is_read_with_a_size_cap(tmp_path):
    scen = small_scenario(tmp_path / "s.yaml", replicates=1, ticks=False)
    out = tmp_path / "o"
    r = _limited(["run", scen, "--out", out, "--scheduler-file", "/dev/zero"])
    assert r.returncode == 2, r.stderr[-2000:]
    assert "/dev/zero" in r.stderr and "bytes" in r.stderr and "Traceback" not in r.stderr
    assert not out.exists()


def test_a_big_scheduler_file_is_not_echoed(tmp_path, capsys):
    scen = small_scenario(tmp_path / "s.yaml", replicates=1, ticks=False)
    big = tmp_path / "sched.json"
    big.write_text(json.dumps({"address": "tcp://" + "x" * 30_000}))
    args = ["run", str(scen), "--out", str(tmp_path / "o"), "--scheduler-file", str(big)]
    assert cli(args) == 2
    err = capsys.readouterr().err
    assert "sched.json" in err and len(err) < 1000


@pytest.mark.parametrize("value", ["-5", "nan", "inf", "soon"])
def test_a_bad_connect_timeout_names_the_variable(tmp_path, capsys, monkeypatch, value):
    scen = small_scenario(tmp_path / "s.yaml", replicates=1, ticks=False)
    monkeypatch.setenv("CULTURE_SIM_CONNECT_TIMEOUT", value)
    args = ["run", str(scen), "--out", str(tmp_path / "o"), "--scheduler", "tcp://127.0.0.1:9"]
    assert cli(args) == 2
    err = capsys.readouterr().err
    assert "CULTURE_SIM_CONNECT_TIMEOUT" in err and "127.0.0.1:9" not in err


def test_edge_list_memory_is_bounded_by_its_size(tmp_path):
    import tracemalloc

    from culture_sim.scenario.graphs import file_agent_ids, read_graph_file

    path = tmp_path / "g.txt"
    n = 20_000
    path.write_text("".join(f"{k} {(k * 7919) % k if k else 1}\n" for k in range(1, n)))
    size = path.stat().st_size
    tracemalloc.start()
    try:
        ids = file_agent_ids(str(path))  # the names only: no graph is built for them
        names_peak = tracemalloc.get_traced_memory()[1]
        del ids
        tracemalloc.reset_peak()
        graph = read_graph_file(str(path), undirected=True)
        graph_peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert graph.number_of_nodes() == n
    # a name costs a str, a dict slot and two list slots (about 250 bytes with the sorted copy
    # and the numbered names compared) for about 7 bytes of file (a line holds two names)
    assert names_peak < 40 * size
    # the graph: what the limits count per line before building it
    assert graph_peak < GRAPH_LINE_BYTES * (n - 1)


def test_an_edge_list_too_big_for_the_memory_limit_is_refused_before_it_is_built(
    tmp_path, capsys, monkeypatch
):
    (tmp_path / "g.txt").write_text("".join(f"{k} {k + 1}\n" for k in range(2000)))
    scen = tmp_path / "s.yaml"
    scen.write_text(FILE_SCENARIO)
    monkeypatch.setenv("CULTURE_SIM_MAX_RUN_BYTES", "1.5e6")
    monkeypatch.setattr(nx.DiGraph, "add_edge", _refuse)
    assert cli(["validate", str(scen)]) == 2
    err = capsys.readouterr().err
    assert "graph.path" in err and "2,000 edges" in err and "1.5 MB" in err


def test_memory_limits_are_shown_in_readable_units(tmp_path, capsys, monkeypatch):
    scen = small_scenario(tmp_path / "s.yaml", replicates=1, ticks=False)
    monkeypatch.setenv("CULTURE_SIM_MAX_RUN_BYTES", "1e3")
    assert cli(["validate", str(scen)]) == 2
    err = capsys.readouterr().err
    assert "1,000 bytes" in err and "0.0 GB" not in err


# --- no write through a planted link ---------------------------------------------------------
def _ran(tmp_path, figures: bool = False) -> tuple[Path, Path]:
    """A small scenario and its complete results folder."""
    scen = small_scenario(tmp_path / "s.yaml", replicates=2, ticks=False)
    if figures:
        scen.write_text(scen.read_text().replace("figures: false", "figures: true"))
    out = tmp_path / "out"
    assert cli(["run", str(scen), "--out", str(out), "--quiet", "--workers", "1"]) == 0
    return scen, out


def _files(out: Path) -> dict[str, bytes]:
    """The folder's files and their bytes (but the lock file, which names its last holder)."""
    return {
        p.name: p.read_bytes()
        for p in out.iterdir()
        if p.is_file() and p.name != ".culture-sim.lock"
    }


def _outside(tmp_path) -> Path:
    victim = tmp_path / "victim.txt"
    victim.write_text("precious\n")
    return victim


def test_a_lock_file_planted_as_a_link_is_not_written_through(tmp_path, capsys):
    scen = small_scenario(tmp_path / "s.yaml", replicates=1, ticks=False)
    victim = _outside(tmp_path)
    out = tmp_path / "out"
    out.mkdir()
    (out / ".culture-sim.lock").symlink_to(victim)
    assert cli(["run", str(scen), "--out", str(out), "--quiet", "--workers", "1"]) == 2
    assert victim.read_text() == "precious\n"
    err = capsys.readouterr().err
    assert ".culture-sim.lock" in err and "link" in err and "Traceback" not in err


@pytest.mark.parametrize("command", ["resume", "plot", "analyse"])
def test_figures_linked_elsewhere_get_no_png(tmp_path, capsys, command):
    scen, out = _ran(tmp_path, figures=command == "resume")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    shutil.rmtree(out / "figures", ignore_errors=True)
    (out / "figures").symlink_to(elsewhere, target_is_directory=True)
    args = {
        "resume": ["run", str(scen), "--out", str(out), "--quiet", "--resume"],
        "plot": ["plot", str(out)],
        "analyse": ["analyse", str(out)],
    }[command]
    cli(args)
    assert list(elsewhere.iterdir()) == []
    assert "Traceback" not in capsys.readouterr().err


@pytest.mark.parametrize("name", [".summary.csv.tmp", "summary.csv", "report.md", ".report.md.tmp"])
def test_analyse_does_not_write_through_a_planted_file_link(tmp_path, name):
    _, out = _ran(tmp_path)
    victim = _outside(tmp_path)
    (out / name).symlink_to(victim)
    cli(["analyse", str(out)])
    assert victim.read_text() == "precious\n"
    for written in ("summary.csv", "report.md"):
        assert not (out / written).is_symlink()


@pytest.mark.parametrize(
    "name", ["runs.csv", "exposures.csv", ".culture-sim.journal", ".runs.csv.tmp", "points.csv"]
)
def test_resume_does_not_write_through_a_planted_table_link(tmp_path, capsys, name):
    scen, out = _ran(tmp_path)
    victim = _outside(tmp_path)
    (out / name).unlink(missing_ok=True)
    (out / name).symlink_to(victim)
    cli(["run", str(scen), "--out", str(out), "--quiet", "--resume"])
    assert victim.read_text() == "precious\n"
    assert "Traceback" not in capsys.readouterr().err


# --- a resume continues only this tool's folder ----------------------------------------------
def test_resume_refuses_a_folder_this_tool_did_not_write(tmp_path, capsys):
    scen = small_scenario(tmp_path / "s.yaml", replicates=1, ticks=False)
    out = tmp_path / "mine"
    (out / "figures").mkdir(parents=True)
    own = {
        "points.csv": "a,b\n1,2\n",
        "manifest.json": json.dumps({"my": "notes"}),
        "figures/network.png": "not a png",
    }
    for name, text in own.items():
        (out / name).write_text(text)
    assert cli(["run", str(scen), "--out", str(out), "--quiet", "--resume"]) == 2
    err = capsys.readouterr().err
    assert "manifest.json" in err and "culture-sim" in err
    assert {n: (out / n).read_text() for n in own} == own
    assert sorted(p.name for p in out.iterdir()) == ["figures", "manifest.json", "points.csv"]


def test_resume_of_a_complete_parquet_folder_runs_nothing(tmp_path, capsys, monkeypatch):
    pytest.importorskip("pyarrow")
    scen = small_scenario(tmp_path / "s.yaml", replicates=1, ticks=False)
    scen.write_text(scen.read_text().replace("figures: false", "figures: false, format: parquet"))
    out = tmp_path / "out"
    assert cli(["run", str(scen), "--out", str(out), "--quiet", "--workers", "1"]) == 0
    before = _files(out)
    assert "runs.parquet" in before and "runs.csv" not in before
    from culture_sim.batch.workers import Workers

    monkeypatch.setattr(Workers, "submit", _refuse)  # running anything fails the test
    assert cli(["run", str(scen), "--out", str(out), "--quiet", "--resume"]) == 0
    assert _files(out) == before


def test_a_resume_keeps_the_versions_of_each_part_and_says_when_they_differ(tmp_path, capsys):
    scen = small_scenario(tmp_path / "s.yaml", replicates=2, ticks=False)
    out = tmp_path / "out"
    assert cli(["run", str(scen), "--out", str(out), "--quiet", "--workers", "1"]) == 0
    manifest = json.loads((out / "manifest.json").read_text())
    manifest["dependencies"]["numpy"] = "0.0.1"  # the first part ran on another numpy
    for part in manifest.get("parts", []):
        part["dependencies"]["numpy"] = "0.0.1"
    (out / "manifest.json").write_text(json.dumps(manifest))
    lines = (out / "runs.csv").read_text().splitlines(keepends=True)
    (out / "runs.csv").write_text("".join(lines[:-1]))  # the last run is lost
    capsys.readouterr()
    assert cli(["run", str(scen), "--out", str(out), "--quiet", "--resume"]) == 0
    err = capsys.readouterr().err
    assert "numpy 0.0.1 -> " in err
    parts = json.loads((out / "manifest.json").read_text())["parts"]
    assert [p["dependencies"]["numpy"] for p in parts][0] == "0.0.1"
    assert parts[-1]["dependencies"]["numpy"] == np.__version__
    assert len(parts) == 2


# --- aliased paths ---------------------------------------------------------------------------
ALIAS_SCENARIO = """\
name: alias
seed: 3
exposures: 2
agents:
  - {id: m, lengths: [20, 20, 20], behaviour: "([10,10,0]^3 [0,10,0]^3)^2"}
  - {id: a, lengths: [20, 20, 20]}
graph: {kind: chain}
output: {figures: false}
"""


@pytest.mark.parametrize(
    "extra",
    [
        {"sweep": {"agents[1].lengths[0]": [10, 20], "agents.1.lengths.0": [30, 40]}},
        {"sweep": {"alice": [{"looseness": 0.1}], "alice.looseness": [0.2, 0.3]}},
        {"sweep": {"agents.1.lengths": [[10, 10, 10]], "agents[1].lengths[2]": [5, 6]}},
        {
            "sweep": {"alice.looseness": [0.1, 0.2]},
            "design": {
                "kind": "lhs",
                "samples": 2,
                "parameters": {" alice.looseness": {"low": 0, "high": 0.3}},
            },
        },
        {
            "sweep": {"agents[1].lengths[0]": [10, 20]},
            "design": {
                "kind": "lhs",
                "samples": 2,
                "parameters": {"agents.1.lengths.0": {"low": 5, "high": 30}},
            },
        },
    ],
)
def test_two_spellings_of_one_path_are_refused(tmp_path, capsys, extra):
    import yaml

    data = yaml.safe_load(ALIAS_SCENARIO) | extra
    scen = tmp_path / "s.yaml"
    scen.write_text(yaml.safe_dump(data))
    out = tmp_path / "out"
    assert cli(["run", str(scen), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "sweep" in err or "design" in err
    assert "same value" in err and "Traceback" not in err
    assert not out.exists()


# --- values that are not data ----------------------------------------------------------------
@pytest.mark.parametrize("name", ['=HYPERLINK("http://x")', "@SUM(1+1)", "+1", "-cmd", "a\x00b"])
def test_agent_ids_a_spreadsheet_would_run_are_refused(tmp_path, capsys, name):
    scen = tmp_path / "s.yaml"
    scen.write_text(ALIAS_SCENARIO.replace("id: a,", f"id: {json.dumps(name)},"))
    assert cli(["run", str(scen), "--out", str(tmp_path / "out"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "agents[1].id" in err and "agent id" in err and "Traceback" not in err
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("name", ["=1+1", "@x", "a\x00b"])
def test_graph_file_node_names_a_spreadsheet_would_run_are_refused(tmp_path, capsys, name):
    (tmp_path / "g.txt").write_text(f"0 1\n1 {name}\n")
    scen = tmp_path / "s.yaml"
    scen.write_text(FILE_SCENARIO)
    assert cli(["validate", str(scen)]) == 2
    err = capsys.readouterr().err
    assert "graph.path (line 2)" in err and name not in err and "Traceback" not in err


# --- the view server answers its own address only --------------------------------------------
def _ask(kind: str, headers: dict) -> list:
    """What :class:`OwnAddressOnly` on 127.0.0.1:8765 sends back for one request."""
    import asyncio

    from culture_sim.viz.guard import OwnAddressOnly

    sent: list = []

    async def app(scope, receive, send):
        sent.append("served")

    async def receive():
        return {"type": "websocket.connect"}

    async def send(message):
        sent.append(message)

    scope = {
        "type": kind,
        "headers": [(k.encode(), v.encode()) for k, v in headers.items()],
    }
    asyncio.run(OwnAddressOnly(app, "127.0.0.1", 8765)(scope, receive, send))
    return sent


@pytest.mark.parametrize(
    "headers",
    [
        {"host": "evil.example:8765"},  # DNS rebinding: another name, resolved to 127.0.0.1
        {"host": "127.0.0.1:9999"},
        {},
        {"host": "127.0.0.1:8765", "origin": "http://evil.example"},  # cross-site
        {"host": "127.0.0.1:8765", "origin": "null"},
    ],
)
@pytest.mark.parametrize("kind", ["http", "websocket"])
def test_the_view_server_refuses_other_hosts_and_origins(kind, headers):
    sent = _ask(kind, headers)
    assert "served" not in sent
    if kind == "websocket":
        assert sent == [{"type": "websocket.close", "code": 1008}]
    else:
        assert sent[0]["status"] == 403


@pytest.mark.parametrize(
    "headers",
    [
        {"host": "127.0.0.1:8765"},
        {"host": "localhost:8765", "origin": "http://localhost:8765"},
        {"host": "127.0.0.1:8765", "origin": "http://127.0.0.1:8765"},
    ],
)
@pytest.mark.parametrize("kind", ["http", "websocket"])
def test_the_view_server_serves_its_own_address(kind, headers):
    assert _ask(kind, headers) == ["served"]


def test_the_view_server_is_started_behind_the_guard(tmp_path, monkeypatch):
    pytest.importorskip("solara")
    import uvicorn

    from culture_sim.viz import app as viz_app
    from culture_sim.viz.guard import OwnAddressOnly

    started = {}
    monkeypatch.setattr(uvicorn, "run", lambda app, **kw: started.update(app=app, **kw))
    scen = small_scenario(tmp_path / "s.yaml", replicates=1, ticks=False)
    viz_app.serve(scen, port=8799)
    assert isinstance(started["app"], OwnAddressOnly)
    assert started["app"].hosts >= {"127.0.0.1:8799"} and started["port"] == 8799


# --- a replayed manifest is checked ----------------------------------------------------------
def _edit_manifest(out: Path, change, rehash: bool = True) -> None:
    from culture_sim.batch.manifest import content_sha256

    manifest = json.loads((out / "manifest.json").read_text())
    change(manifest["scenario"]["content"])
    if rehash:
        manifest["scenario"]["content_sha256"] = content_sha256(manifest["scenario"]["content"])
    (out / "manifest.json").write_text(json.dumps(manifest))


def test_plot_rechecks_the_limits_of_an_edited_manifest(tmp_path):
    _, out = _ran(tmp_path)

    def huge(content):
        content["replicates"] = 100_000  # 10^8 runs: deriving them would need terabytes
        content["sweep"] = {"alice.looseness": [k / 1000 for k in range(1000)]}

    _edit_manifest(out, huge)
    r = _limited(["plot", out], gb=3)
    assert "MemoryError" not in r.stderr and "Traceback" not in r.stderr, r.stderr[-3000:]
    assert "CULTURE_SIM_MAX_RUNS" in r.stderr


@pytest.mark.parametrize("rehash", [True, False])
def test_plot_does_not_draw_another_scenario_than_the_tables_hold(tmp_path, capsys, rehash):
    _, out = _ran(tmp_path)
    from culture_sim.figures import plot_results

    _edit_manifest(out, lambda c: c.update(seed=c["seed"] + 1), rehash=rehash)
    capsys.readouterr()
    plot_results(out, processes=1)  # in this process: its messages are captured
    err = capsys.readouterr().err
    assert "manifest.json" in err and ("seed" in err or "content_sha256" in err)
    assert not (out / "figures" / "traces.png").exists()


@pytest.mark.parametrize(
    ("block", "field"),
    [
        ({"kind": "complete"}, "graph.kind"),
        ({"kind": "generator", "name": "complete_graph"}, "graph.params"),
        ({"kind": "generator", "name": "erdos_renyi_graph", "params": {"p": 0.9}}, "graph.params"),
        (
            {"kind": "generator", "name": "random_geometric_graph", "params": {"radius": 2}},
            "graph.params",
        ),
    ],
)
def test_a_graph_too_big_for_the_memory_limit_is_refused_before_it_is_built(
    monkeypatch, block, field
):
    from culture_sim.scenario import ScenarioError, build_graph

    monkeypatch.setenv("CULTURE_SIM_MAX_RUN_BYTES", "1e6")
    monkeypatch.setattr(nx.DiGraph, "add_edges_from", _refuse)
    monkeypatch.setattr(nx.Graph, "add_edges_from", _refuse)
    with pytest.raises(ScenarioError, match="CULTURE_SIM_MAX_RUN_BYTES") as err:
        build_graph(block, [str(k) for k in range(3000)])
    assert err.value.path == field


# --- errors name the cause -------------------------------------------------------------------
def test_a_graphml_key_named_where_is_an_ordinary_attribute(tmp_path, capsys):
    g = nx.path_graph(4)
    nx.set_node_attributes(g, "here", "where")
    nx.write_graphml(g, tmp_path / "g.graphml")
    scen = tmp_path / "s.yaml"
    scen.write_text(FILE_SCENARIO.replace("g.txt", "g.graphml"))
    assert cli(["validate", str(scen)]) == 0, capsys.readouterr().err


def test_a_link_loop_as_out_is_named_as_such(tmp_path, capsys):
    scen = small_scenario(tmp_path / "s.yaml", replicates=1, ticks=False)
    (tmp_path / "loop").symlink_to(tmp_path / "loop")
    assert cli(["run", str(scen), "--out", str(tmp_path / "loop" / "x"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "loop of symbolic links" in err and "RuntimeError" not in err


def test_a_long_out_path_is_not_echoed_whole(tmp_path, capsys):
    scen = small_scenario(tmp_path / "s.yaml", replicates=1, ticks=False)
    out = tmp_path / ("x" * 300) / ("y" * 4000)
    assert cli(["run", str(scen), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "Error:" not in err and len(err) < 1000


def test_a_deleted_working_folder_is_named(tmp_path, monkeypatch, capsys):
    scen = small_scenario(tmp_path / "s.yaml", replicates=1, ticks=False)
    gone = tmp_path / "gone"
    gone.mkdir()
    monkeypatch.chdir(gone)
    gone.rmdir()
    assert cli(["run", str(scen), "--out", "x", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "current folder" in err and "FileNotFoundError" not in err


def test_a_step_that_does_not_divide_360_names_its_field(tmp_path, capsys):
    scen = small_scenario(tmp_path / "s.yaml", replicates=1, ticks=False)
    assert cli(["validate", str(scen), "--set", "step=7"]) == 2
    assert "step: expected a divisor of 360" in capsys.readouterr().err


def test_dropping_every_imitator_is_an_invalid_scenario(tmp_path, capsys):
    scen = tmp_path / "s.yaml"
    scen.write_text(
        ALIAS_SCENARIO.replace("graph: {kind: chain}", "graph: {kind: edges, edges: [[a, m]]}")
        + "isolated_imitators: drop\n"
    )
    assert cli(["validate", str(scen)]) == 2
    assert "isolated_imitators" in capsys.readouterr().err


def test_a_refused_resume_leaves_no_lock_file(tmp_path, capsys):
    scen = small_scenario(tmp_path / "s.yaml", replicates=1, ticks=False)
    out = tmp_path / "out"
    out.mkdir()
    (out / "notes.txt").write_text("mine\n")
    assert cli(["run", str(scen), "--out", str(out), "--quiet", "--resume"]) == 2
    assert sorted(p.name for p in out.iterdir()) == ["notes.txt"]


@pytest.mark.parametrize(
    ("code", "words"),
    [
        (28, "make room"),  # ENOSPC
        (30, "read-only"),  # EROFS
        (13, "permission denied"),  # EACCES
    ],
)
def test_a_write_error_says_its_cause_and_exits_3(tmp_path, monkeypatch, capsys, code, words):
    from culture_sim.batch.folder import ResultsFolder

    scen = small_scenario(tmp_path / "s.yaml", replicates=1, ticks=False)
    real = ResultsFolder.write

    def fail(self, out):
        real(self, out)
        raise OSError(code, os.strerror(code), str(self.path / "runs.csv"))

    monkeypatch.setattr(ResultsFolder, "write", fail)
    assert cli(["run", str(scen), "--out", str(tmp_path / "o"), "--quiet", "--workers", "1"]) == 3
    err = capsys.readouterr().err
    assert words in err and "runs.csv" in err
    others = [w for _, w in [(28, "make room"), (30, "read-only"), (13, "permission denied")]]
    assert not any(w in err for w in others if w != words)


@pytest.mark.parametrize("damage", ["headers only", "garbage"])
def test_analyse_of_tables_that_are_not_results_says_so(tmp_path, capsys, damage):
    _, out = _ran(tmp_path)
    for table in out.glob("*.csv"):
        text = table.read_text()
        if damage == "headers only":
            table.write_text(text.splitlines(keepends=True)[0])
        else:
            table.write_text(text + 'garbage,,,"\n')
    assert cli(["analyse", str(out)]) == 2
    err = capsys.readouterr().err
    assert "runs" in err and "Error:" not in err
