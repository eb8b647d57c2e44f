"""Fuzzing hostile inputs (hypothesis, bounded time): a clear exit, never a traceback.

Four kinds of input, each drawn at random: ``--set`` values, graph files (edge lists and
GraphML), generator parameters (in a process whose address space is capped, so that an
unbounded allocation fails the test instead of the machine), and results folders damaged by
hand (tables, manifest and journal cut, edited or replaced; links planted under any name the
tool writes). Every command must end with one of its documented exit codes and a message of
its own (the command line's catch-all, which names an exception type, counts as a failure),
and nothing outside the results folder may change.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from batch_fake import small_scenario
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from culture_sim.cli import main as cli

pytestmark = pytest.mark.timeout(300)

#: What the command line prints for an exception it did not expect (its catch-all).
CATCH_ALL = "set CULTURE_SIM_DEBUG=1"
FUZZ = settings(
    max_examples=80,
    deadline=None,
    derandomize=False,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)


def _clean(code: int, err: str, codes=(0, 1, 2, 3)) -> None:
    assert code in codes, err[-2000:]
    assert CATCH_ALL not in err and "Traceback" not in err, err[-2000:]


# --- --set values ----------------------------------------------------------------------------
SET_PATHS = [
    "alice.looseness",
    "alice.proposals",
    "exposures",
    "step",
    "ticks_per_exposure",
    "agents[1].lengths[0]",
    "agents.1.lengths",
    "agents[0].behaviour",
    "graph",
    "graph.kind",
    "alice.metric.action",
    "agents[9].id",
    "",
    "sweep.alice.looseness",
]
YAML_VALUES = st.one_of(
    st.sampled_from(
        ["1e308", "-1", "nan", "inf", "[]", "{}", "null", "..", "/etc/passwd", "'=1+1'", "7"]
    ),
    st.integers(-(10**20), 10**20).map(str),
    st.floats(allow_nan=True).map(repr),
    st.text(max_size=30),
)


@FUZZ
@given(path=st.sampled_from(SET_PATHS), value=YAML_VALUES)
def test_set_values_never_see_a_traceback(tmp_path, capsys, path, value):
    scen = small_scenario(tmp_path / "s.yaml", replicates=1, ticks=False)
    code = cli(["validate", str(scen), "--set", f"{path}={value}"])
    _clean(code, capsys.readouterr().err, codes=(0, 2))


# --- graph files -----------------------------------------------------------------------------
NAMES = st.one_of(
    st.sampled_from(["0", "1", "2", "=x", "@y", "a\x00b", "-1", "3.5", "é", "#"]),
    st.text(min_size=1, max_size=6),
)
EDGE_LINES = st.lists(
    st.tuples(NAMES, NAMES, st.sampled_from(["", " 1", " 0", " -1", " nan", " 1e308", " x"])),
    max_size=12,
).map(lambda edges: "".join(f"{u} {v}{w}\n" for u, v, w in edges))
GRAPHML = st.sampled_from(
    [
        "<graphml><graph edgedefault='undirected'><node id='0'/><node id='1'/>"
        "<edge source='0' target='1'/></graph></graphml>",
        "<graphml><key id='w' for='node' attr.name='where' attr.type='string'/>"
        "<graph edgedefault='directed'><node id='0'><data key='w'>x</data></node>"
        "<node id='1'/><edge source='0' target='1'/><edge source='1' target='0'/>"
        "</graph></graphml>",
        "<graphml><graph><node id='0'/></graph>",
        "<!DOCTYPE x [<!ENTITY a 'aaaa'>]><graphml>&a;</graphml>",
        "",
        "\x00\xff",
    ]
)
GRAPH_SCENARIO = """\
name: fuzz-graph
exposures: 2
population:
  embodiments: [{{lengths: [20, 20, 20]}}]
  demonstrators: [{{node: 0, behaviour: "([10,10,0]^3 [0,10,0]^3)^2"}}]
graph: {{kind: file, path: {name}, undirected: {undirected}}}
output: {{figures: false}}
"""


@FUZZ
@given(
    body=st.one_of(EDGE_LINES, GRAPHML, st.binary(max_size=200).map(lambda b: b.decode("latin-1"))),
    graphml=st.booleans(),
    undirected=st.booleans(),
)
def test_graph_files_never_see_a_traceback(tmp_path, capsys, body, graphml, undirected):
    name = "g.graphml" if graphml else "g.txt"
    (tmp_path / name).write_bytes(body.encode("utf-8", "surrogatepass"))
    scen = tmp_path / "s.yaml"
    scen.write_text(GRAPH_SCENARIO.format(name=name, undirected=str(undirected).lower()))
    code = cli(["validate", str(scen)])
    _clean(code, capsys.readouterr().err, codes=(0, 2))


# --- generator parameters, with the address space capped -------------------------------------
GENERATOR_FUZZ = textwrap.dedent(
    """
    import resource, sys
    limit = 3 * 2**30
    resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
    from hypothesis import given, settings, strategies as st
    from culture_sim.scenario import ScenarioError, build_graph
    from culture_sim.scenario.graphs import GENERATOR_ALLOW_LIST, generator_params

    numbers = st.one_of(
        st.integers(-10**15, 10**15), st.floats(allow_nan=True, allow_infinity=True),
        st.sampled_from([0, 1, 2, 10**8, 10**12, 0.5, True, "x", [1, 10**9], []]),
    )

    @settings(max_examples=120, deadline=None, derandomize=False, database=None)
    @given(name=st.sampled_from(GENERATOR_ALLOW_LIST), data=st.data(),
           n=st.sampled_from([1, 2, 7, 40]))
    def fuzz(name, data, n):
        keys = generator_params(name)
        params = data.draw(st.dictionaries(st.sampled_from(keys), numbers) if keys else st.just({}))
        try:
            build_graph({"kind": "generator", "name": name, "params": params, "seed": 1},
                        [str(k) for k in range(n)])
        except ScenarioError:
            pass

    fuzz()
    print("ok")
    """
)


def test_generator_parameters_never_allocate_without_bound():
    env = {**os.environ, "CULTURE_SIM_MAX_RUN_BYTES": str(10**9)}
    r = subprocess.run(
        [sys.executable, "-c", GENERATOR_FUZZ],
        capture_output=True,
        text=True,
        timeout=240,
        env=env,
    )
    assert r.returncode == 0 and r.stdout.strip().endswith("ok"), r.stderr[-3000:]


# --- results folders damaged by hand ---------------------------------------------------------
@pytest.fixture(scope="module")
def complete(tmp_path_factory):
    """A small scenario and its complete results folder (copied by each example)."""
    base = tmp_path_factory.mktemp("complete")
    scen = small_scenario(base / "s.yaml", replicates=2, ticks=True)
    out = base / "out"
    assert cli(["run", str(scen), "--out", str(out), "--quiet", "--workers", "1"]) == 0
    return scen, out


WRITTEN_NAMES = [
    ".culture-sim.lock",
    ".culture-sim.journal",
    "runs.csv",
    "exposures.csv",
    "ticks.csv",
    "points.csv",
    "manifest.json",
    ".manifest.json.tmp",
    ".runs.csv.tmp",
    "summary.csv",
    ".summary.csv.tmp",
    "report.md",
    "figures",
]
DAMAGE = st.one_of(
    st.tuples(st.just("cut"), st.sampled_from(WRITTEN_NAMES), st.floats(0, 1)),
    st.tuples(st.just("append"), st.sampled_from(WRITTEN_NAMES), st.binary(max_size=80)),
    st.tuples(
        st.just("json"),
        st.just("manifest.json"),
        st.sampled_from(
            [[], {}, {"package": {"name": "culture-sim"}}, {"scenario": []}, "x", None, 1e308]
        ),
    ),
    st.tuples(st.just("link"), st.sampled_from(WRITTEN_NAMES), st.sampled_from(["file", "dir"])),
)


def _damage(out: Path, victim: Path, victim_dir: Path, how) -> None:
    kind, name, arg = how
    target = out / name
    if kind == "link":
        if target.is_dir() and not target.is_symlink():
            shutil.rmtree(target)
        else:
            target.unlink(missing_ok=True)
        target.symlink_to(victim if arg == "file" else victim_dir)
    elif kind == "json":
        target.write_text(json.dumps(arg))
    elif target.is_file():
        data = target.read_bytes()
        target.write_bytes(data[: int(len(data) * arg)] if kind == "cut" else data + arg)


def _outside(root: Path, out: Path) -> dict:
    """Every file under ``root`` outside ``out``, with its bytes (links not followed)."""
    found = {}
    for dirpath, _dirnames, filenames in os.walk(root):
        here = Path(dirpath)
        if here == out or out in here.parents:
            continue
        for f in filenames:
            p = here / f
            found[str(p)] = None if p.is_symlink() else p.read_bytes()
    return found


@FUZZ
@given(
    damages=st.lists(DAMAGE, min_size=1, max_size=3), command=st.sampled_from(["run", "analyse"])
)
def test_damaged_folders_never_see_a_traceback_nor_a_write_outside(
    tmp_path_factory, capsys, complete, damages, command
):
    scen, original = complete
    root = tmp_path_factory.mktemp("damaged")
    out = root / "out"
    shutil.copytree(original, out, symlinks=True)
    victim, victim_dir = root / "victim.txt", root / "victim"
    victim.write_text("precious\n")
    victim_dir.mkdir()
    for how in damages:
        _damage(out, victim, victim_dir, how)
    before = _outside(root, out)
    args = {
        "run": ["run", str(scen), "--out", str(out), "--quiet", "--resume", "--no-plots"],
        "analyse": ["analyse", str(out)],
    }[command]
    code = cli(args)
    _clean(code, capsys.readouterr().err)
    assert _outside(root, out) == before
    assert list(victim_dir.iterdir()) == []
