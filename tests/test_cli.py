"""The culture-sim command line, end to end (subprocesses on small scenarios) and in-process."""

from __future__ import annotations

import copy
import csv
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from test_scenario import BAD, BASE

from culture_sim.cli import main

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "scenarios"

# The contract's columns (docs/results.md), written out here on purpose.
EXPOSURE_COLS = [
    "agent",
    "generation",
    "model",
    "role",
    "n_joints",
    "lengths",
    "exposure",
    "error",
    "error_action",
    "error_state",
    "error_effect",
    "library_keys",
    "library_actions",
    "distinct_actions",
    "trace_distance_to_model",
    "shape_disparity_to_model",
    "action_identity_to_model",
    "trace_distance_to_origin",
    "shape_disparity_to_origin",
    "action_identity_to_origin",
    "action_edit_distance_to_origin",
    "distance",
    "tradition",
    "acquired",
]
RUN_COLS = [
    "status",
    "message",
    "wall_s",
    "n_agents",
    "n_edges",
    "converged_tick",
    "traditions",
    "diversity_shannon",
    "diversity_simpson",
    "consensus",
    "stable_tick",
    "consensus_tick",
    "spread_share",
    "t50",
    "spread_radius",
    "acquisition_distance_rho",
]
TICK_COLS = ["agent", "exposure", "tick", "action", "state", "tip_x", "tip_y", "error"]


def cli(*args, cwd=None, timeout=300):
    env = dict(os.environ, PYTHONWARNINGS="ignore")
    env.pop("CULTURE_SIM_DEBUG", None)
    return subprocess.run(
        [sys.executable, "-m", "culture_sim", *map(str, args)],
        capture_output=True,
        text=True,
        cwd=cwd,
        env=env,
        timeout=timeout,
    )


def read(path: Path) -> tuple[list[str], list[dict]]:
    with open(path, newline="") as f:
        reader = csv.DictReader(f)
        rows = list(reader)
    return list(reader.fieldnames), rows


def in_order(head: list[str], columns: list[str]) -> bool:
    """Whether ``columns`` all appear in ``head``, in this order (later additions may follow)."""
    return [c for c in head if c in columns] == columns


def check_folder(out: Path, swept: list[str], n_runs: int, ticks: bool) -> tuple[list, list]:
    head, rows = read(out / "exposures.csv")
    assert in_order(head, ["run_id", "replicate", "seed", "point_id", *swept, *EXPOSURE_COLS])
    assert {"birth", "age", "majority_share"} <= set(head)  # the transmission and turnover columns
    rhead, runs = read(out / "runs.csv")
    assert in_order(rhead, ["run_id", "replicate", "seed", "point_id", *swept, *RUN_COLS])
    assert {"majority_share", "tradition_survival"} <= set(rhead)
    assert [int(r["run_id"]) for r in runs] == list(range(n_runs))
    assert {r["status"] for r in runs} == {"ok"}
    assert {r["role"] for r in rows} <= {"demonstrator", "imitator"}
    assert all(
        set(r["lengths"].split("|"))
        and all(x.replace(".", "").isdigit() for x in r["lengths"].split("|"))
        for r in rows
    )
    assert (out / "ticks.csv").is_file() == ticks
    if ticks:
        head = ["run_id", "replicate", "seed", "point_id", *swept, *TICK_COLS]
        assert read(out / "ticks.csv")[0] == head
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["scenario"]["content"]["name"]
    assert {p.name for p in (out / "figures").glob("*.png")} >= {
        "learning_curves.png",
        "network.png",
        "traces.png",
    }
    return rows, runs


# --- end to end -------------------------------------------------------------------------------
def test_chain_end_to_end(tmp_path):
    out = tmp_path / "chain"
    r = cli(
        "run",
        SCENARIOS / "chain.yaml",
        "--out",
        out,
        "--workers",
        1,
        "--quiet",
        "--set",
        "replicates=2",
        "--set",
        "exposures=3",
    )
    assert r.returncode == 0, r.stderr
    assert r.stdout == ""
    rows, runs = check_folder(out, [], 2, ticks=True)
    # generational: the demonstrator's 3 exposures, each imitator's 3 + 1 demonstration
    assert len(rows) == 2 * (3 + 4 + 4)
    assert {(r["agent"], r["generation"], r["model"]) for r in rows if r["role"] == "imitator"} == {
        ("imitator0", "1", "model0"),
        ("imitator1", "2", "imitator0"),
    }
    assert {r["lengths"] for r in rows if r["agent"] == "imitator0"} == {"30|30"}
    assert all(r["n_agents"] == "3" and r["n_edges"] == "2" for r in runs)
    ticks = read(out / "ticks.csv")[1]
    assert {t["action"].count("|") for t in ticks if t["agent"] == "imitator0"} == {1}


def test_ring_end_to_end(tmp_path):
    out = tmp_path / "ring"
    r = cli(
        "run",
        SCENARIOS / "ring.yaml",
        "--out",
        out,
        "--workers",
        1,
        "--quiet",
        "--set",
        "replicates=2",
        "--set",
        "exposures=2",
    )
    assert r.returncode == 0, r.stderr
    rows, runs = check_folder(out, [], 2, ticks=False)
    assert len(rows) == 2 * 6 * 2
    assert {r["role"] for r in rows} == {"imitator"}
    assert {(r["agent"], r["model"]) for r in rows} == {
        ("arm0", "arm5"),
        ("arm1", "arm0"),
        ("arm2", "arm1"),
        ("arm3", "arm2"),
        ("arm4", "arm3"),
        ("arm5", "arm4"),
    }
    assert all(r["n_edges"] == "6" for r in runs)


def test_generated_population_end_to_end(tmp_path):
    out = tmp_path / "pop"
    r = cli(
        "run",
        SCENARIOS / "small_world.yaml",
        "--out",
        out,
        "--workers",
        1,
        "--quiet",
        "--set",
        "population.size=12",
        "--set",
        "replicates=2",
        "--set",
        "exposures=2",
    )
    assert r.returncode == 0, r.stderr
    rows, runs = check_folder(out, [], 2, ticks=False)
    assert len(rows) == 2 * 12 * 2
    assert {r["agent"] for r in rows} == {str(i) for i in range(12)}
    assert {r["n_joints"] for r in rows if r["role"] == "imitator"} == {"3", "5"}
    assert {r["agent"] for r in rows if r["role"] == "demonstrator"} == {"0"}
    # watts_strogatz k=4 on 12 nodes: 24 undirected edges, observed both ways
    assert all(r["n_edges"] == "48" for r in runs)


def test_sweep_end_to_end_with_two_workers(tmp_path):
    out = tmp_path / "sweep"
    r = cli(
        "run",
        SCENARIOS / "sweep.yaml",
        "--out",
        out,
        "--workers",
        2,
        "--set",
        "replicates=2",
        "--set",
        "exposures=2",
    )
    assert r.returncode == 0, r.stderr
    assert str(out) in r.stdout  # the summary names the results folder
    rows, runs = check_folder(out, ["alice.looseness"], 4, ticks=False)
    assert [r["alice.looseness"] for r in runs] == ["0.0", "0.0", "0.1", "0.1"]
    assert [r["replicate"] for r in runs] == ["0", "1", "0", "1"]
    assert len(rows) == 4 * 2 * 2
    assert len({r["seed"] for r in runs}) == 4


def test_embedded_default_runs_without_an_argument(tmp_path):
    r = cli(
        "run",
        "--out",
        tmp_path / "q",
        "--workers",
        1,
        "--quiet",
        "--set",
        "replicates=1",
        "--set",
        "exposures=2",
    )
    assert r.returncode == 0, r.stderr
    manifest = json.loads((tmp_path / "q" / "manifest.json").read_text())
    assert manifest["scenario"]["content"]["name"] == "chain-3-2-3"


def test_same_seed_same_bytes(tmp_path):
    args = ["--workers", 1, "--quiet", "--no-plots", "--set", "replicates=2"]
    args += ["--set", "exposures=2"]
    for name in ("a", "b"):
        assert cli("run", SCENARIOS / "chain.yaml", "--out", tmp_path / name, *args).returncode == 0
    for table in ("exposures.csv", "ticks.csv"):
        assert (tmp_path / "a" / table).read_bytes() == (tmp_path / "b" / table).read_bytes()


# --- invalid input: exit 2, file + path + expectation, no traceback, nothing written ---------
@pytest.mark.parametrize("label,change,path,expected", BAD, ids=[b[0] for b in BAD])
def test_bad_scenarios_exit_2_in_process(tmp_path, capsys, label, change, path, expected):
    d = copy.deepcopy(BASE)
    change(d)
    f = tmp_path / "bad.yaml"
    f.write_text(yaml.safe_dump(d))
    out = tmp_path / "out"
    assert main(["run", str(f), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert str(f) in err and path in err and "expected" in err and expected in err
    assert "Traceback" not in err
    assert not out.exists()


BAD_FILES = {
    "unknown-key": "name: x\nagents: [{id: a, lengths: [1]}]\ncolour: red\n",
    "python-tag": 'name: !!python/object/apply:os.system ["echo pwned"]\n',
    "not-a-mapping": "- a\n- b\n",
    "alias-bomb": "a: &a [x,x,x,x,x,x,x,x,x,x]\n"
    + "".join(
        f"{c}: &{c} [{','.join(['*' + p] * 10)}]\n"
        for p, c in zip("abcdefg", "bcdefgh", strict=True)
    ),
    "behaviour": "name: x\nagents:\n  - {id: m, lengths: [20, 20], behaviour: '[10,0,0]^2'}\n",
}


@pytest.mark.parametrize("name", sorted(BAD_FILES))
def test_bad_scenarios_exit_2_through_the_command(tmp_path, name):
    f = tmp_path / f"{name}.yaml"
    f.write_text(BAD_FILES[name])
    out = tmp_path / "out"
    for cmd in (["run", f, "--out", out], ["validate", f]):
        r = cli(*cmd)
        assert r.returncode == 2, (r.stdout, r.stderr)
        assert str(f) in r.stderr and "expected" in r.stderr
        assert "Traceback" not in r.stderr and "pwned" not in r.stdout
        assert not out.exists()


def test_not_utf8_through_the_command(tmp_path):
    f = tmp_path / "latin.yaml"
    f.write_bytes(b"name: caf\xe9\n")
    r = cli("run", f, "--out", tmp_path / "out")
    assert r.returncode == 2 and "UTF-8" in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "out").exists()


def test_bad_command_lines_exit_2(tmp_path):
    for args in (
        ["run", SCENARIOS / "chain.yaml", "--workers", "0"],
        ["run", SCENARIOS / "chain.yaml", "--set", "nonsense"],
        ["run", SCENARIOS / "chain.yaml", "--set", "alice.nope=1"],
        ["run", tmp_path / "missing.yaml"],
        ["bogus-command"],
        ["plot", tmp_path],
    ):
        r = cli(*args, "--out", tmp_path / "o") if args[0] == "run" else cli(*args)
        assert r.returncode == 2, (args, r.stderr)
        assert "Traceback" not in r.stderr
    assert not (tmp_path / "o").exists()


def test_run_into_a_non_empty_folder_exits_2(tmp_path, capsys):
    out = tmp_path / "full"
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    assert (
        main(
            [
                "run",
                str(SCENARIOS / "chain.yaml"),
                "--out",
                str(out),
                "--quiet",
                "--set",
                "replicates=1",
                "--set",
                "exposures=1",
            ]
        )
        == 2
    )
    assert "Traceback" not in capsys.readouterr().err
    assert sorted(p.name for p in out.iterdir()) == ["keep.txt"]


# --- the other commands -------------------------------------------------------------------------
def test_help_lists_the_commands():
    r = cli("--help")
    assert r.returncode == 0
    for command in ("run", "validate", "schema", "plot", "view", "reproduce"):
        assert command in r.stdout
    exe = shutil.which("culture-sim")
    if exe:
        assert subprocess.run([exe, "run", "--help"], capture_output=True).returncode == 0


def test_validate_prints_runs_and_every_default(capsys):
    assert main(["validate", str(SCENARIOS / "sweep.yaml"), "--set", "replicates=3"]) == 0
    text = capsys.readouterr().out
    assert "runs: 6 = 2 sweep point(s) x 3 replicate(s)" in text
    resolved = yaml.safe_load(text.split("# resolved scenario (every default shown)\n", 1)[1])
    assert resolved["alice"]["generator"] == "random"  # a default the file does not write
    assert resolved["graph"] == {"kind": "chain"}
    assert resolved["ticks_per_exposure"] == 72


@pytest.mark.parametrize("command", ["validate", "run"])
def test_a_scenario_of_one_run_is_built_once_by_its_check_and_its_command(
    command, tmp_path, monkeypatch, capsys
):
    from culture_sim.scenario import parts

    made = []

    def counted(sc, seed):
        made.append(seed)
        return build_parts(sc, seed)

    build_parts = parts.build_parts
    monkeypatch.setattr(parts, "build_parts", counted)
    args = [command, str(SCENARIOS / "small_world.yaml"), "--set", "replicates=1"]
    if command == "run":
        args += ["--set", "exposures=1", "--out", str(tmp_path / "r"), "--no-plots"]
        args += ["--workers", "1", "--quiet"]
    assert main(args) == 0
    capsys.readouterr()
    # the check's agents and graph are the run's (describe's, for validate): one build
    assert len(made) == 1


def test_schema_is_json(capsys):
    assert main(["schema"]) == 0
    schema = json.loads(capsys.readouterr().out)
    assert set(schema["properties"]) >= {
        "name",
        "seed",
        "replicates",
        "exposures",
        "protocol",
        "ticks_per_exposure",
        "agents",
        "population",
        "graph",
        "alice",
        "sweep",
        "output",
    }
    assert schema["additionalProperties"] is False


@pytest.mark.parametrize(
    "command,module",
    [
        (["view", "SCEN"], "culture_sim.viz.app"),
        (["reproduce", "--quick"], "culture_sim.paper.reproduce"),
    ],
)
def test_missing_optional_modules_exit_2(monkeypatch, capsys, command, module):
    monkeypatch.setitem(sys.modules, module, None)  # importing it now fails
    command = [str(SCENARIOS / "chain.yaml") if c == "SCEN" else c for c in command]
    assert main(command) == 2
    err = capsys.readouterr().err
    assert module in err and "not available" in err and "Traceback" not in err


def test_view_and_reproduce_call_the_other_layers(monkeypatch):
    import types

    calls = {}
    app = types.ModuleType("culture_sim.viz.app")
    app.serve = lambda path, host, port: calls.setdefault("serve", (path, host, port))
    rep = types.ModuleType("culture_sim.paper.reproduce")
    rep.reproduce = lambda **kw: calls.setdefault("reproduce", kw) and 0
    monkeypatch.setitem(sys.modules, "culture_sim.viz.app", app)
    monkeypatch.setitem(sys.modules, "culture_sim.paper.reproduce", rep)
    chain = str(SCENARIOS / "chain.yaml")
    assert main(["view", chain, "--port", "8999"]) == 0
    assert calls["serve"] == (chain, "127.0.0.1", 8999)
    assert main(["reproduce", "--out", "x", "--quick", "--only", "s7_1", "--workers", "1"]) == 0
    assert calls["reproduce"] == {
        "out": "x",
        "quick": True,
        "docs": None,
        "workers": 1,
        "engine": None,
        "only": ["s7_1"],
        "analyse_only": False,
        "scenarios": None,
    }


def test_one_parser_owns_every_subcommand_and_its_options(capsys):
    from culture_sim.cli import build_parser

    parser = build_parser()
    args = parser.parse_args(["reproduce", "--engine", "reference", "--analyse-only"])
    assert (args.engine, args.analyse_only) == ("reference", True)
    args = parser.parse_args(["run", "--sweep", "m:f", "--no-plots"])
    assert (args.sweep, args.no_plots) == ("m:f", True)
    assert main(["reproduce", "--workers", "0"]) == 2
    assert "--workers" in capsys.readouterr().err
    assert main(["reproduce", "--only", "s7_9"]) == 2
    assert "unknown experiment 's7_9'" in capsys.readouterr().err
    with pytest.raises(SystemExit) as e:
        main(["reproduce", "--engine", "warp"])
    assert e.value.code == 2
    # no other module of the package builds a parser
    import culture_sim

    root = Path(culture_sim.__file__).parent
    builders = sorted(
        str(p.relative_to(root))
        for p in root.rglob("*.py")
        if "ArgumentParser(" in p.read_text(encoding="utf-8")
    )
    assert builders == ["cli/parser.py"]


def test_plot_redraws_a_results_folder(tmp_path):
    out = tmp_path / "r"
    args = ["--workers", "1", "--quiet", "--no-plots", "--set", "replicates=1"]
    args += ["--set", "exposures=1"]
    assert main(["run", str(SCENARIOS / "ring.yaml"), "--out", str(out), *args]) == 0
    assert not list(out.glob("figures/*.png"))
    r = cli("plot", out)
    assert r.returncode == 0, r.stderr
    assert (out / "figures" / "learning_curves.png").is_file()
    assert (out / "figures" / "traces.png").is_file(), r.stderr
