"""Results folders that nothing can damage: a test (at least) per finding of the review.

Each test reproduces a finding as a one-line user action: a name or ``--out`` escaping the
results parent, two writers on one folder, a resume of a changed scenario or a damaged folder,
inputs that would take unbounded memory, orphans after the driver is killed, hangs, numbers
that overflow, messages that name nothing or echo a file, and the precision of ``lengths``.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from batch_fake import make_sweep, read_rows, same_results, small_scenario

from culture_sim import run_scenario
from culture_sim.batch import ResultsFolderError
from culture_sim.cli import main as cli

TESTS = Path(__file__).parent
ENV = {**os.environ, "PYTHONPATH": os.pathsep.join([str(TESTS), os.environ.get("PYTHONPATH", "")])}

pytestmark = pytest.mark.timeout(300)


def _batch_cmd(out, *extra):
    return [
        sys.executable,
        "-m",
        "culture_sim.batch",
        "--sweep",
        "batch_fake:env_sweep",
        "--out",
        str(out),
        "--no-plots",
        "--quiet",
        *extra,
    ]


def _wait_for_lines(path: Path, n: int, proc, timeout=120) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and proc.poll() is None:
        if path.exists() and path.read_text().count("\n") >= n:
            return
        time.sleep(0.01)
    raise AssertionError(f"{path} did not reach {n} lines (driver exit code {proc.poll()})")


# --- 1. confinement ---------------------------------------------------------------------------
def test_name_dotdot_cannot_escape_reports(tmp_path, monkeypatch, capsys):
    scen = small_scenario(tmp_path / "base.yaml", replicates=1, ticks=False)
    work = tmp_path / "d"
    work.mkdir()
    (work / "manifest.json").write_text("{}")
    monkeypatch.chdir(work)
    assert cli(["run", str(scen), "--quiet", "--set", "name=.."]) == 2
    assert "reports" in capsys.readouterr().err
    assert (work / "manifest.json").read_text() == "{}"
    assert sorted(p.name for p in work.iterdir()) == ["manifest.json"]


def test_out_that_resolves_to_its_parent_is_refused(tmp_path, monkeypatch, capsys):
    scen = small_scenario(tmp_path / "base.yaml", replicates=1, ticks=False)
    work = tmp_path / "d"
    work.mkdir()
    (work / "manifest.json").write_text("{}")
    monkeypatch.chdir(work)
    assert cli(["run", str(scen), "--quiet", "--out", "new/.."]) == 2
    assert "new/.." in capsys.readouterr().err
    assert sorted(p.name for p in work.iterdir()) == ["manifest.json"]


# --- 2. one writer per folder -----------------------------------------------------------------
def test_second_writer_is_refused_at_once_naming_the_holder(tmp_path):
    out = tmp_path / "out"
    env = {**ENV, "CULTURE_SIM_TEST_SWEEP": json.dumps({"replicates": 12, "sleep": 0.3})}
    proc = subprocess.Popen(
        _batch_cmd(out, "--workers", "1"), env=env, stderr=subprocess.PIPE, text=True
    )
    try:
        _wait_for_lines(out / "runs.csv", 2, proc)
        with pytest.raises(ResultsFolderError) as e:
            run_scenario(
                make_sweep(replicates=12, sleep=0.3), out, workers=1, resume=True, plots=False
            )
        assert str(proc.pid) in str(e.value)
    finally:
        proc.kill()
        proc.wait(timeout=30)


# --- 3. honest resume -------------------------------------------------------------------------
GRAPH_SCENARIO = """\
name: graph-file
seed: 3
exposures: 2
agents:
  - {id: m, lengths: [20, 20, 20], behaviour: "([10,10,0]^3 [0,10,0]^3)^2"}
  - {id: a, lengths: [20, 20, 20]}
  - {id: b, lengths: [30, 30]}
graph: {kind: file, path: g.txt}
output: {figures: false}
"""


def test_resume_refuses_an_edited_graph_file(tmp_path, capsys):
    (tmp_path / "g.txt").write_text("m a\na b\n")
    scen = tmp_path / "s.yaml"
    scen.write_text(GRAPH_SCENARIO)
    out = tmp_path / "out"
    assert cli(["run", str(scen), "--out", str(out), "--quiet", "--workers", "1"]) == 0
    (tmp_path / "g.txt").write_text("m a\nm b\n")
    before = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}
    capsys.readouterr()
    assert cli(["run", str(scen), "--out", str(out), "--quiet", "--resume"]) == 2
    assert "g.txt" in capsys.readouterr().err
    assert {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()} == before


def test_resume_refuses_an_unreadable_manifest(tmp_path, capsys):
    scen = small_scenario(tmp_path / "s.yaml", replicates=1, ticks=False)
    out = tmp_path / "out"
    assert cli(["run", str(scen), "--out", str(out), "--quiet", "--workers", "1"]) == 0
    (out / "manifest.json").write_text("{not json")
    capsys.readouterr()
    args = ["run", str(scen), "--out", str(out), "--quiet", "--resume", "--set", "exposures=5"]
    assert cli(args) == 2
    assert "manifest.json" in capsys.readouterr().err


def test_resume_reruns_a_run_truncated_in_another_table(tmp_path):
    full = tmp_path / "full"
    run_scenario(make_sweep(replicates=2), full, workers=1, progress=False, plots=False)
    out = tmp_path / "out"
    run_scenario(make_sweep(replicates=2), out, workers=1, progress=False, plots=False)
    lines = (out / "exposures.csv").read_text().splitlines(keepends=True)
    (out / "exposures.csv").write_text("".join(lines[:-2]))  # the last run lost two rows
    summary = run_scenario(
        make_sweep(replicates=2), out, workers=1, resume=True, progress=False, plots=False
    )
    assert summary.skipped == 3
    same_results(full, out)


def test_resume_drops_unknown_run_ids(tmp_path):
    full = tmp_path / "full"
    run_scenario(make_sweep(replicates=2), full, workers=1, progress=False, plots=False)
    out = tmp_path / "out"
    run_scenario(make_sweep(replicates=2), out, workers=1, progress=False, plots=False)
    runs = (out / "runs.csv").read_text().splitlines(keepends=True)
    bogus = "999" + runs[1][runs[1].index(",") :]
    (out / "runs.csv").write_text("".join(runs) + bogus)
    run_scenario(make_sweep(replicates=2), out, workers=1, resume=True, progress=False, plots=False)
    same_results(full, out)


# --- 4. bounded memory ------------------------------------------------------------------------
def test_sweep_size_limit_at_validation_names_the_number(tmp_path, monkeypatch, capsys):
    scen = tmp_path / "s.yaml"
    text = small_scenario(tmp_path / "base.yaml", replicates=1).read_text()
    text = text.replace(
        "  alice.looseness: [0.0, 0.2]\n",
        "  alice.looseness: [0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9]\n"
        "  alice.proposals: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10]\n"
        "  exposures: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10]\n",
    )
    scen.write_text(text)
    monkeypatch.setenv("CULTURE_SIM_MAX_RUNS", "500")
    assert cli(["validate", str(scen)]) == 2
    err = capsys.readouterr().err
    assert "1,000" in err and "500" in err


DESIGN_SCENARIO = """\
name: big-design
replicates: {replicates}
exposures: 2
agents:
  - {{id: m, lengths: [20, 20, 20], behaviour: "([10,10,0]^3 [0,10,0]^3)^2"}}
  - {{id: i, lengths: [20, 20, 20]}}
design:
  kind: {kind}
  samples: {samples}
  parameters:
    alice.looseness: {{low: 0.0, high: 0.4}}
    alice.proposals: {{low: 1, high: 1000}}
    alice.proprioception: {{values: [false, true]}}
"""


@pytest.mark.parametrize(
    ("kind", "samples", "replicates", "runs"),
    [
        ("lhs", 1_000_000, 2, 2_000_000),  # samples points
        ("random", 600_000, 2, 1_200_000),
        ("sobol", 2**18, 1, 2**18 * (3 + 2)),  # N (D + 2) points
        ("morris", 300_000, 1, 300_000 * (3 + 1)),  # N (D + 1) points
        ("grid", 1_000, 1, 1_000 * 1_000 * 2),  # float: samples values; integer: every one
    ],
)
def test_design_size_is_checked_before_any_point_is_drawn(
    tmp_path, capsys, monkeypatch, kind, samples, replicates, runs
):
    import culture_sim.scenario.design as design

    def refuse(*args, **kwargs):
        raise AssertionError("the design's points were drawn before its size was checked")

    monkeypatch.setattr(design, "_unit_sample", refuse)
    monkeypatch.setattr(design.itertools, "product", refuse)
    scen = tmp_path / "s.yaml"
    scen.write_text(DESIGN_SCENARIO.format(kind=kind, samples=samples, replicates=replicates))
    assert cli(["validate", str(scen)]) == 2
    err = capsys.readouterr().err
    assert f"{runs:,} runs" in err and "1,000,000" in err and "design" in err


@pytest.mark.parametrize("kind", ["lhs", "random", "halton", "sobol", "morris", "grid"])
def test_design_size_is_the_number_of_points_drawn(tmp_path, kind):
    from culture_sim.scenario import count_points, expand_runs, load_scenario
    from culture_sim.scenario.design import design_of

    scen = tmp_path / "s.yaml"
    scen.write_text(DESIGN_SCENARIO.format(kind=kind, samples=4, replicates=3))
    text = scen.read_text().replace("high: 1000", "high: 3")
    scen.write_text(text)
    s = load_scenario(str(scen))
    assert count_points(s) == len(design_of(s).points)
    assert len(expand_runs(s)) == 3 * count_points(s)


def test_default_run_limit_is_a_million():
    from culture_sim.scenario.limits import max_runs

    assert max_runs() == 10**6


def test_period_and_rotation_are_linear_in_the_exposure_length():
    import tracemalloc

    from culture_sim.measures import cyclic_key, minimal_period

    T = 100_000
    codes = np.tile(np.array([4, 1, 7, 1], dtype=np.int64), T // 4)
    tracemalloc.start()
    try:
        assert minimal_period(codes) == 4
        assert minimal_period(np.arange(T)) == T
        actions = np.zeros((T, 3), dtype=np.int64)
        actions[::4, 0] = 10
        key = cyclic_key(np.roll(actions, 3, axis=0))
        assert key == cyclic_key(actions)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 200 * T * 8  # linear (a T x T int64 array would be 80 GB)


def test_minimal_period_and_rotation_agree_with_brute_force():
    from culture_sim.measures.periods import (
        min_rotation,
        minimal_period,
        period_linear,
        rotation_linear,
    )

    rng = np.random.default_rng(0)
    for _ in range(300):
        c = rng.integers(0, 3, size=int(rng.integers(1, 12)))
        T = len(c)
        want = next(p for p in range(1, T + 1) if all(c[t] == c[t + p] for t in range(T - p)))
        assert minimal_period(c) == period_linear(c.astype(np.int64)) == want
        rots = [tuple(np.roll(c, -k)) for k in range(T)]
        assert tuple(min_rotation(c)) == min(rots)
        assert tuple(np.roll(c, -rotation_linear(c.tolist()))) == min(rots)


def test_run_memory_limit_at_validation(tmp_path, capsys):
    scen = tmp_path / "s.yaml"
    scen.write_text(
        "name: big\npopulation: {size: 1000000, embodiments: [{lengths: [20, 20, 20]}]}\n"
        "graph: {kind: generator, name: path_graph}\nticks_per_exposure: 1000000\n"
    )
    assert cli(["validate", str(scen)]) == 2
    err = capsys.readouterr().err
    assert "ticks_per_exposure" in err and "GB" in err


# --- 5. signals and orphans -------------------------------------------------------------------
def _descendants(pid: int) -> list:
    import psutil

    return psutil.Process(pid).children(recursive=True)


def _signal_driver(proc, sig, started, timeout: float = 30) -> list:
    """Once ``started()`` returns, send ``sig`` to the driver ``proc`` and see it all end.

    Returns the processes the driver had started (taken just before the signal); none of them
    may be alive 10 s after the driver exited. Whatever happens, nothing is left running.
    """
    import psutil

    kids = []
    try:
        started()
        kids = _descendants(proc.pid)
        os.kill(proc.pid, sig)
        proc.wait(timeout=timeout)
        gone, alive = psutil.wait_procs(kids, timeout=10)
        assert not alive, f"still running 10 s after {sig.name}: {alive}"
    finally:
        for p in kids:
            if p.is_running():
                p.kill()
        if proc.poll() is None:
            proc.kill()
    return kids


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL, signal.SIGHUP])
def test_killed_driver_leaves_no_process_and_resumes_to_the_same_bytes(tmp_path, sig):
    out = tmp_path / "out"
    env = {**ENV, "CULTURE_SIM_TEST_SWEEP": json.dumps({"replicates": 12, "sleep": 0.1})}
    cmd = _batch_cmd(out, "--workers", "2")
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    kids = _signal_driver(proc, sig, lambda: _wait_for_lines(out / "runs.csv", 4, proc))
    assert len(kids) >= 3  # the fork server and two workers (and the resource tracker)
    if sig != signal.SIGKILL:
        assert json.loads((out / "manifest.json").read_text())["status"] == "interrupted"
        assert proc.returncode == 128 + sig
    r = subprocess.run(cmd + ["--resume"], env=env, capture_output=True, text=True, timeout=240)
    assert r.returncode == 0, r.stderr
    full = tmp_path / "full"
    run_scenario(make_sweep(replicates=12), full, workers=1, progress=False, plots=False)
    same_results(full, out)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_stopped_reproduction_stops_every_sweep_it_drives(tmp_path, sig):
    # reproduce drives two sweeps at once from threads of the driver, where Python cannot
    # catch signals: a stop signal must still end both sweeps cleanly (exit 128 + n with a
    # message, every manifest complete or interrupted, none left "running", no process left)
    out = tmp_path / "paper"
    cmd = [sys.executable, "-m", "culture_sim", "reproduce", "--out", str(out)]
    cmd += ["--docs", str(tmp_path / "docs")]
    proc = subprocess.Popen(cmd, env=ENV, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)

    def a_sweep_started():
        deadline = time.monotonic() + 120
        while not list(out.glob("*/manifest.json")) and time.monotonic() < deadline:
            assert proc.poll() is None, proc.stderr.read().decode()
            time.sleep(0.05)

    _signal_driver(proc, sig, a_sweep_started, timeout=60)
    err = proc.stderr.read().decode()
    assert proc.returncode == 128 + sig, err
    assert f"interrupted by {sig.name}" in err
    statuses = [json.loads(m.read_text())["status"] for m in out.glob("*/manifest.json")]
    assert "interrupted" in statuses and set(statuses) <= {"complete", "interrupted"}, statuses


# --- 6. no hangs ------------------------------------------------------------------------------
def test_missing_scheduler_file_fails_quickly(tmp_path):
    scen = small_scenario(tmp_path / "s.yaml", replicates=1, ticks=False)
    r = subprocess.run(
        [sys.executable, "-m", "culture_sim", "run", str(scen), "--out", str(tmp_path / "o")]
        + ["--scheduler-file", str(tmp_path / "nonexistent.json")],
        env=ENV,
        capture_output=True,
        text=True,
        timeout=90,
    )
    assert r.returncode == 2 and "nonexistent.json" in r.stderr
    assert not (tmp_path / "o").exists()


def test_garbage_scheduler_file_names_the_file(tmp_path, capsys):
    scen = small_scenario(tmp_path / "s.yaml", replicates=1, ticks=False)
    bad = tmp_path / "sched.json"
    bad.write_text("garbage")
    args = ["run", str(scen), "--out", str(tmp_path / "o"), "--scheduler-file", str(bad)]
    assert cli(args) == 2
    err = capsys.readouterr().err
    assert "sched.json" in err and "AssertionError" not in err


def test_silent_scheduler_address_times_out(tmp_path):
    scen = small_scenario(tmp_path / "s.yaml", replicates=1, ticks=False)
    with socket.socket() as listener:
        listener.bind(("127.0.0.1", 0))
        listener.listen(8)  # accepts connections (in the kernel) but never answers
        address = f"tcp://127.0.0.1:{listener.getsockname()[1]}"
        r = subprocess.run(
            [sys.executable, "-m", "culture_sim", "run", str(scen), "--out", str(tmp_path / "o")]
            + ["--scheduler", address],
            env={**ENV, "CULTURE_SIM_CONNECT_TIMEOUT": "3"},
            capture_output=True,
            text=True,
            timeout=120,
        )
    assert r.returncode == 2 and address in r.stderr


def test_run_timeout_marks_a_stopped_run_failed_and_goes_on(tmp_path):
    from batch_fake import stop_run

    sweep = make_sweep(replicates=2)
    summary = run_scenario(
        sweep, tmp_path / "out", workers=2, run_fn=stop_run, run_timeout=3, plots=False
    )
    assert (summary.ok, summary.failed) == (3, 1)
    rows = read_rows(tmp_path / "out" / "runs.csv")
    status = {r[0]: r[rows[0].index("message")] for r in rows[1:]}
    assert "3" in status["0"] and "timeout" in status["0"].lower()


def test_run_timeout_on_the_command_line(tmp_path):
    env = {**ENV, "CULTURE_SIM_TEST_SWEEP": json.dumps({"replicates": 1})}
    r = subprocess.run(
        _batch_cmd(tmp_path / "out", "--run-timeout", "0"),
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 2 and "--run-timeout" in r.stderr


# --- 7. numbers -------------------------------------------------------------------------------
@pytest.mark.parametrize("weight", ["-1", "0", "nan", "inf", "1e308"])
def test_edge_list_weights_are_checked(tmp_path, capsys, weight):
    (tmp_path / "g.txt").write_text(f"m a 1\na b {weight}\n")
    scen = tmp_path / "s.yaml"
    scen.write_text(GRAPH_SCENARIO)
    assert cli(["validate", str(scen)]) == 2
    err = capsys.readouterr().err
    assert "graph.path" in err and "line 2" in err and "weight" in err


@pytest.mark.parametrize("name", ["g.graphml", "g.txt"])
def test_graph_file_size_is_checked_before_it_is_read(tmp_path, capsys, monkeypatch, name):
    import networkx as nx

    def refuse(*args, **kwargs):
        raise AssertionError("the graph file was read before its size was checked")

    monkeypatch.setattr(nx, "read_graphml", refuse)
    monkeypatch.setattr(Path, "read_text", refuse)  # the edge list's reader
    body = "m a 1\na b 1\n" + "# padding\n" * 300  # 3,012 bytes
    (tmp_path / name).write_text(body)
    scen = tmp_path / "s.yaml"
    scen.write_text(GRAPH_SCENARIO.replace("g.txt", name))
    monkeypatch.setenv("CULTURE_SIM_MAX_GRAPH_BYTES", "2000")
    args = ["run", str(scen), "--out", str(tmp_path / "out"), "--quiet", "--workers", "1"]
    assert cli(args) == 2
    err = capsys.readouterr().err
    assert name in err and "3,012 bytes" in err and "2,000 bytes" in err and "Assertion" not in err
    assert "CULTURE_SIM_MAX_GRAPH_BYTES" in err
    assert not (tmp_path / "out").exists()


def test_default_graph_file_limit():
    from culture_sim.scenario.limits import max_graph_bytes

    assert max_graph_bytes() == 100 * 10**6  # the limit docs/reliability.md gives


@pytest.mark.parametrize("weight", ["-1", "0", "NaN", "INF"])
def test_graphml_weights_are_checked(tmp_path, capsys, weight):
    (tmp_path / "g.graphml").write_text(
        '<?xml version="1.0" encoding="UTF-8"?>\n'
        '<graphml xmlns="http://graphml.graphdrawing.org/xmlns">\n'
        '<key id="w" for="edge" attr.name="weight" attr.type="double"/>\n'
        '<graph edgedefault="directed"><node id="m"/><node id="a"/><node id="b"/>\n'
        f'<edge source="m" target="a"><data key="w">{weight}</data></edge>\n'
        '<edge source="a" target="b"/></graph></graphml>\n'
    )
    scen = tmp_path / "s.yaml"
    scen.write_text(GRAPH_SCENARIO.replace("g.txt", "g.graphml"))
    assert cli(["validate", str(scen)]) == 2
    assert "weight" in capsys.readouterr().err


@pytest.mark.parametrize(
    "override, field",
    [
        ("agents[0].lengths=[1e308, 20, 20]", "agents[0].lengths[0]"),
        ("alice.metric={action: 1e308, state: 1e308}", "alice.metric.action"),
        ("graph={kind: edges, edges: [[m, a, 1e308], [a, b, 1e308]]}", "graph.edges[0][2]"),
    ],
)
def test_finite_numbers_that_overflow_are_refused(tmp_path, capsys, override, field):
    (tmp_path / "g.txt").write_text("m a\na b\n")
    scen = tmp_path / "s.yaml"
    scen.write_text(GRAPH_SCENARIO)
    assert cli(["validate", str(scen), "--set", override]) == 2
    assert field in capsys.readouterr().err


# --- 8. messages and exit codes ---------------------------------------------------------------
def test_graph_file_contents_are_never_echoed(tmp_path, capsys):
    (tmp_path / "g.txt").write_text("SECRET_TOKEN=hunter2 x y z\n")
    scen = tmp_path / "s.yaml"
    scen.write_text(GRAPH_SCENARIO)
    assert cli(["validate", str(scen)]) == 2
    err = capsys.readouterr().err
    assert "graph.path" in err and "line 1" in err
    assert "hunter2" not in err and "SECRET" not in err


def test_unknown_node_of_a_graph_file_is_not_echoed(tmp_path, capsys):
    (tmp_path / "g.txt").write_text("m a\nPASSWORD=hunter2 b\n")
    scen = tmp_path / "s.yaml"
    scen.write_text(GRAPH_SCENARIO)
    assert cli(["validate", str(scen)]) == 2
    err = capsys.readouterr().err
    assert "graph.path" in err and "hunter2" not in err


def test_deeply_nested_behaviour_names_the_field(tmp_path, capsys):
    scen = small_scenario(tmp_path / "s.yaml", replicates=1, ticks=False)
    deep = "(" * 3000 + "[10,10,0]" + ")" * 3000
    assert cli(["validate", str(scen), "--set", f"agents[0].behaviour={deep}"]) == 2
    err = capsys.readouterr().err
    assert "agents[0].behaviour" in err and "RecursionError" not in err


def test_nan_weight_is_reported_as_nan(tmp_path, capsys):
    scen = small_scenario(tmp_path / "s.yaml", replicates=1, ticks=False)
    assert cli(["validate", str(scen), "--set", "alice.metric.action=.nan"]) == 2
    err = capsys.readouterr().err
    assert "got None" not in err and "nan" in err


def test_plot_exits_non_zero_when_every_figure_failed(tmp_path, monkeypatch, capsys):
    import culture_sim.figures.core as plots

    scen = small_scenario(tmp_path / "s.yaml", replicates=1, ticks=False)
    out = tmp_path / "out"
    assert cli(["run", str(scen), "--out", str(out), "--quiet", "--workers", "1"]) == 0

    def broken(results):
        raise RuntimeError("cannot draw")

    monkeypatch.setattr(plots, "FIGURES", {"a": broken, "b": broken})
    monkeypatch.setattr(plots, "FIGURE_MODULES", [])  # no module registers working figures
    assert cli(["plot", str(out)]) == 1


def test_view_on_a_busy_port_exits_2(tmp_path, capsys):
    scen = small_scenario(tmp_path / "s.yaml", replicates=1, ticks=False)
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen(1)
        port = busy.getsockname()[1]
        assert cli(["view", str(scen), "--port", str(port)]) == 2
    assert str(port) in capsys.readouterr().err


def test_full_disk_names_the_path_and_has_its_own_exit_code(tmp_path, monkeypatch, capsys):
    import errno

    from culture_sim.batch.folder import ResultsFolder

    scen = small_scenario(tmp_path / "s.yaml", replicates=1, ticks=False)
    out = tmp_path / "out"

    def full(self, result):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(ResultsFolder, "write", full)
    code = cli(["run", str(scen), "--out", str(out), "--quiet", "--workers", "1"])
    err = capsys.readouterr().err
    assert code == 3
    assert str(out) in err and "No space left" in err


# --- 9. full precision ------------------------------------------------------------------------
def test_lengths_are_written_with_full_precision(tmp_path):
    scen = small_scenario(tmp_path / "s.yaml", replicates=1, ticks=False)
    out = tmp_path / "out"
    args = ["run", str(scen), "--out", str(out), "--quiet", "--workers", "1"]
    assert cli(args + ["--set", "agents[1].lengths=[30.1234567, 30]"]) == 0
    rows = read_rows(out / "exposures.csv")
    k = rows[0].index("lengths")
    assert {r[k] for r in rows[1:]} == {"20|20|20", "30.1234567|30"}


def test_empty_set_path_says_what_is_expected(tmp_path, capsys):
    scen = small_scenario(tmp_path / "s.yaml", replicates=1, ticks=False)
    assert cli(["validate", str(scen), "--set", "="]) == 2
    err = capsys.readouterr().err
    assert "expected an empty path" not in err and "non-empty" in err


def test_a_long_list_is_not_called_an_alias_bomb(tmp_path, capsys, monkeypatch):
    from culture_sim.scenario import load

    monkeypatch.setattr(load, "MAX_EXPANDED_NODES", 1000)  # the limit is 10^6: parsing is slow
    scen = tmp_path / "s.yaml"
    scen.write_text("name: x\nreplicates: [" + "1, " * 1000 + "1]\n")
    assert cli(["validate", str(scen)]) == 2
    err = capsys.readouterr().err
    assert "1,000 YAML nodes" in err and "alias" not in err
    scen.write_text(
        "name: x\nl: &a [1, 2, 3, 4, 5, 6, 7, 8, 9, 10]\nm: &b [*a, *a, *a, *a, *a]\n"
        "n: [*b, *b, *b, *b, *b, *b, *b, *b, *b, *b, *b, *b, *b, *b, *b, *b, *b, *b]\n"
    )
    assert cli(["validate", str(scen)]) == 2
    assert "alias bomb" in capsys.readouterr().err
