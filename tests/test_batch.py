"""The batch runner on local executors: same bytes, failures, dead workers, resume.

Real processes throughout (a process pool of 2 workers, subprocesses killed with SIGKILL).
The scenario layer is stood in for by ``batch_fake`` where a test needs hooks (a run that
raises, a worker that dies); the real scenario layer and CLI elsewhere.
"""

from __future__ import annotations

import csv
import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from batch_fake import (
    fake_run,
    make_sweep,
    read_rows,
    same_results,
    small_scenario,
    without_wall,
)

from culture_sim import run_scenario
from culture_sim.batch import ResultsFolderError, cores
from culture_sim.batch.layout import SUMMARY_COLUMNS
from culture_sim.model.model import EXPOSURE_COLUMNS

TESTS = Path(__file__).parent
ENV = {**os.environ, "PYTHONPATH": os.pathsep.join([str(TESTS), os.environ.get("PYTHONPATH", "")])}

pytestmark = pytest.mark.timeout(300)


def _cli(*args, **kw):
    return subprocess.run(
        [sys.executable, "-m", "culture_sim", *args], capture_output=True, text=True, env=ENV, **kw
    )


# --- what the tables hold ---------------------------------------------------------------------
def test_tables_hold_the_model_records_exactly(tmp_path):
    sweep = make_sweep(points=(0.0, 0.2), replicates=2, ticks=True)
    summary = run_scenario(sweep, tmp_path / "out", workers=1, progress=False, plots=False)
    assert (summary.total, summary.ok, summary.failed, summary.exit_code) == (4, 4, 0, 0)

    rows = read_rows(tmp_path / "out" / "exposures.csv")
    header, body = rows[0], rows[1:]
    assert header == [
        "run_id",
        "replicate",
        "seed",
        "point_id",
        "alice.looseness",
        *EXPOSURE_COLUMNS,
    ]
    # 3 arms x 3 exposures per run, sorted by run_id, then agent, then exposure
    assert len(body) == 4 * 3 * 3
    keys = [(int(r[0]), r[5], int(r[11])) for r in body]
    assert keys == sorted(keys)
    # every cell reads back to the model's own value (floats exactly: repr round-trips)
    for spec in make_sweep(points=(0.0, 0.2), replicates=2, ticks=True).runs:
        mine = [r for r in body if int(r[0]) == spec.run_id]
        assert [int(r[2]) for r in mine] == [spec.seed] * 9
        assert {float(r[4]) for r in mine} == {spec.point["alice.looseness"]}
        model_rows = {(d["agent"], d["exposure"]): d for d in fake_run(spec).exposures}
        for r in mine:
            want = model_rows[(r[5], int(r[11]))]
            for col, text in zip(EXPOSURE_COLUMNS, r[5:], strict=True):
                v = want[col]
                if v is None:
                    assert text == ""
                elif isinstance(v, float):
                    assert float(text) == v, col
                elif col != "lengths":
                    assert text == str(v), col
    runs = read_rows(tmp_path / "out" / "runs.csv")
    assert [r[0] for r in runs[1:]] == ["0", "1", "2", "3"]
    assert {r[runs[0].index("status")] for r in runs[1:]} == {"ok"}
    ticks = read_rows(tmp_path / "out" / "ticks.csv")
    assert ticks[0] == [
        "run_id",
        "replicate",
        "seed",
        "point_id",
        "alice.looseness",
        "agent",
        "exposure",
        "tick",
        "action",
        "state",
        "tip_x",
        "tip_y",
        "error",
    ]
    tkeys = [(int(r[0]), r[5], int(r[6]), int(r[7])) for r in ticks[1:]]
    assert tkeys == sorted(tkeys) and len(set(tkeys)) == len(tkeys)

    manifest = json.loads((tmp_path / "out" / "manifest.json").read_text())
    assert manifest["status"] == "complete"
    assert manifest["runs"] == {"total": 4, "ok": 4, "failed": 0}
    assert manifest["engine"]["kind"] == "serial"
    assert manifest["dependencies"]["numpy"]
    assert manifest["started"] <= manifest["finished"]


def test_serial_and_process_pool_write_the_same_bytes(tmp_path):
    a = run_scenario(
        make_sweep(replicates=4, ticks=True),
        tmp_path / "serial",
        workers=1,
        progress=False,
        plots=False,
    )
    b = run_scenario(
        make_sweep(replicates=4, ticks=True),
        tmp_path / "pool",
        workers=2,
        progress=False,
        plots=False,
        max_in_flight=3,
    )
    assert a.engine["kind"] == "serial" and b.engine == {"kind": "process-pool", "workers": 2}
    same_results(tmp_path / "serial", tmp_path / "pool", ticks=True)


# --- the default pool ---------------------------------------------------------------------------
@pytest.mark.skipif(cores() < 2, reason="the default pool needs two cores")
def test_default_pool_has_a_worker_per_core_and_gives_the_serial_bytes(tmp_path):
    default = run_scenario(make_sweep(replicates=2), tmp_path / "d", progress=False, plots=False)
    assert default.engine == {"kind": "process-pool", "workers": min(cores(), 4)}
    run_scenario(make_sweep(replicates=2), tmp_path / "one", workers=1, progress=False, plots=False)
    same_results(tmp_path / "one", tmp_path / "d")


def test_a_single_run_stays_in_this_process(tmp_path):
    one = make_sweep(points=(0.0,), replicates=1)
    summary = run_scenario(one, tmp_path / "one", progress=False, plots=False)
    assert summary.engine == {"kind": "serial", "workers": 1}
    assert summary.ok == summary.total == 1


def test_real_scenario_through_the_cli_serial_and_pool(tmp_path):
    scen = small_scenario(tmp_path / "s.yaml", replicates=2)
    one = _cli("run", str(scen), "--out", str(tmp_path / "one"), "--workers", "1", "--quiet")
    two = _cli("run", str(scen), "--out", str(tmp_path / "two"), "--workers", "2")
    assert one.returncode == 0, one.stderr
    assert two.returncode == 0, two.stderr
    assert "completed" in two.stdout and str(tmp_path / "two") in two.stdout
    same_results(tmp_path / "one", tmp_path / "two", ticks=True)
    runs = read_rows(tmp_path / "one" / "runs.csv")
    assert runs[0][:5] == ["run_id", "replicate", "seed", "point_id", "alice.looseness"]
    assert [r[3] for r in runs[1:]] == ["0", "0", "1", "1"]
    assert [r[4] for r in runs[1:]] == ["0.0", "0.0", "0.2", "0.2"]


# --- the results folder -------------------------------------------------------------------------
def test_a_non_empty_folder_is_refused_and_left_alone(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    with pytest.raises(ResultsFolderError, match="not empty"):
        run_scenario(make_sweep(), out, workers=1, progress=False, plots=False)
    assert [p.name for p in out.iterdir()] == ["notes.txt"]
    scen = small_scenario(tmp_path / "s.yaml")
    r = _cli("run", str(scen), "--out", str(out), "--workers", "1")
    assert r.returncode == 2
    assert "not empty" in r.stderr and "Traceback" not in r.stderr
    assert [p.name for p in out.iterdir()] == ["notes.txt"]


def test_resume_of_another_scenario_is_refused(tmp_path):
    run_scenario(make_sweep(replicates=1), tmp_path / "out", workers=1, progress=False, plots=False)
    with pytest.raises(ResultsFolderError, match="different scenario"):
        run_scenario(
            make_sweep(replicates=2),
            tmp_path / "out",
            workers=1,
            resume=True,
            progress=False,
            plots=False,
        )


def test_resume_repairs_half_written_files(tmp_path):
    full = tmp_path / "full"
    run_scenario(make_sweep(replicates=3), full, workers=1, progress=False, plots=False)
    # an interrupted sweep as the runner leaves it: runs 0-2 committed, in completion order;
    # run 4's rows written but not its runs.csv line; a half line at the end of each file
    broken = tmp_path / "broken"
    broken.mkdir()
    exp = (full / "exposures.csv").read_text().splitlines(keepends=True)
    runs = (full / "runs.csv").read_text().splitlines(keepends=True)
    of = {k: [ln for ln in exp[1:] if ln.startswith(f"{k},")] for k in range(6)}
    (broken / "exposures.csv").write_text(
        exp[0] + "".join(of[2] + of[0] + of[1] + of[4]) + of[5][0][:17]
    )
    (broken / "runs.csv").write_text(runs[0] + runs[3] + runs[1] + runs[2] + runs[5][:9])
    (broken / "manifest.json").write_text((full / "manifest.json").read_text())
    # the journal (the commit marks with each run's row counts and hashes) of runs 0-2
    journal = (full / ".culture-sim.journal").read_text().splitlines(keepends=True)
    (broken / ".culture-sim.journal").write_text("".join(journal[:3]))
    summary = run_scenario(
        make_sweep(replicates=3), broken, workers=2, resume=True, progress=False, plots=False
    )
    assert (summary.skipped, summary.ok, summary.failed) == (3, 6, 0)
    same_results(full, broken)
    manifest = json.loads((broken / "manifest.json").read_text())
    assert manifest["status"] == "complete" and len(manifest["resumed"]) == 1


# --- failures -----------------------------------------------------------------------------------
def test_failing_run_and_dying_workers_do_not_stop_the_sweep(tmp_path):
    # run 1 raises; run 3 kills its worker every time; run 4 kills its worker once
    hooks = {1: "fail", 3: "die", 4: "die-once"}
    sweep = make_sweep(replicates=4, hooks=hooks, marker_dir=str(tmp_path))
    summary = run_scenario(sweep, tmp_path / "out", workers=2, progress=False, plots=False)
    assert summary.exit_code == 1
    assert (summary.total, summary.ok, summary.failed) == (8, 6, 2)
    assert summary.pool_replacements >= 2
    rows = read_rows(tmp_path / "out" / "runs.csv")
    head, body = rows[0], rows[1:]
    status = {int(r[0]): (r[head.index("status")], r[head.index("message")]) for r in body}
    assert sorted(status) == list(range(8))
    assert status[1][0] == "failed" and "told to fail, with a two-line message" in status[1][1]
    assert status[3][0] == "failed" and "died" in status[3][1]
    assert all(status[k][0] == "ok" for k in (0, 2, 4, 5, 6, 7))
    assert (tmp_path / "died-4").exists()  # run 4 did kill a worker, then completed
    exposures = read_rows(tmp_path / "out" / "exposures.csv")[1:]
    assert sorted({int(r[0]) for r in exposures}) == [0, 2, 4, 5, 6, 7]
    # the rows of the runs that completed are those of a sweep without the hooks
    clean = tmp_path / "clean"
    run_scenario(make_sweep(replicates=4), clean, workers=1, progress=False, plots=False)
    want = [r for r in read_rows(clean / "exposures.csv")[1:] if int(r[0]) not in (1, 3)]
    assert exposures == want
    assert "failed run 1: RuntimeError" in summary.table()


def test_module_entry_exit_code_1_on_failures(tmp_path):
    env = {
        **ENV,
        "CULTURE_SIM_TEST_SWEEP": json.dumps(
            {"replicates": 2, "hooks": {"2": "fail", "1": "die"}, "marker_dir": str(tmp_path)}
        ),
    }
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "culture_sim.batch",
            "--sweep",
            "batch_fake:env_sweep",
            "--out",
            str(tmp_path / "out"),
            "--workers",
            "2",
            "--no-plots",
        ],
        capture_output=True,
        text=True,
        env=env,
        timeout=240,
    )
    assert r.returncode == 1, r.stderr
    assert "failed" in r.stdout and "runs" in r.stdout
    assert len(read_rows(tmp_path / "out" / "runs.csv")) == 1 + 4


def test_sigkill_midway_then_resume(tmp_path):
    """Kill the driver (and so its pool) with SIGKILL during a sweep; --resume completes it."""
    env = {**ENV, "CULTURE_SIM_TEST_SWEEP": json.dumps({"replicates": 12, "sleep": 0.05})}
    cmd = [
        sys.executable,
        "-m",
        "culture_sim.batch",
        "--sweep",
        "batch_fake:env_sweep",
        "--out",
        str(tmp_path / "out"),
        "--workers",
        "2",
        "--no-plots",
        "--quiet",
    ]
    proc = subprocess.Popen(
        cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True
    )
    try:
        runs = tmp_path / "out" / "runs.csv"
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and proc.poll() is None:
            if runs.exists() and runs.read_text().count("\n") >= 6:  # header + 5 runs
                break
            time.sleep(0.01)
        assert proc.poll() is None, "the sweep ended before it could be killed"
        os.killpg(proc.pid, signal.SIGKILL)  # the driver and its worker processes
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=30)
    done_before = [r[0] for r in read_rows(runs)[1:]]
    assert 5 <= len(done_before) < 24
    r = subprocess.run(cmd + ["--resume"], env=env, capture_output=True, text=True, timeout=240)
    assert r.returncode == 0, r.stderr
    ids = [int(row[0]) for row in read_rows(runs)[1:]]
    assert ids == list(range(24))  # every run exactly once
    full = tmp_path / "full"
    run_scenario(make_sweep(replicates=12), full, workers=1, progress=False, plots=False)
    same_results(full, tmp_path / "out")


def test_csv_lines_stay_lines(tmp_path):
    # a message with commas, quotes and line breaks stays one quoted CSV record
    sweep = make_sweep(replicates=1, hooks={0: "fail"})
    run_scenario(sweep, tmp_path / "out", workers=1, progress=False, plots=False)
    lines = (tmp_path / "out" / "runs.csv").read_text().splitlines()
    assert len(lines) == 3
    row = next(csv.reader([lines[1]]))
    assert row[5] == "failed" and "\n" not in row[6] and "," in row[6]
    # a failed run has no measures: every summary column empty
    assert without_wall(tmp_path / "out" / "runs.csv")[1][7:] == [""] * len(SUMMARY_COLUMNS)


def test_progress_bar_and_silence(tmp_path, capsys):
    run_scenario(make_sweep(replicates=2), tmp_path / "loud", workers=1, progress=True, plots=False)
    err = capsys.readouterr().err
    assert "\r[" in err and "4/4 runs" in err and "ETA" in err and err.endswith("\n")
    summary = run_scenario(
        make_sweep(replicates=2), tmp_path / "quiet", workers=1, progress=False, plots=False
    )
    assert capsys.readouterr().err == ""
    table = summary.table()
    assert re.search(r"^completed +4$", table, re.M) and re.search(r"^failed +0$", table, re.M)
    assert str(tmp_path / "quiet") in table and "exposures.csv" in table


def test_resume_runs_failed_runs_again_and_a_complete_folder_stays(tmp_path):
    out = tmp_path / "out"
    first = run_scenario(
        make_sweep(replicates=2, hooks={1: "fail"}), out, workers=1, progress=False, plots=False
    )
    assert first.failed == 1
    # the failure is gone (a fixed bug, a lost worker): resume runs run 1 again, only it
    second = run_scenario(
        make_sweep(replicates=2), out, workers=1, resume=True, progress=False, plots=False
    )
    assert (second.skipped, second.ok, second.failed, second.exit_code) == (3, 4, 0, 0)
    clean = tmp_path / "clean"
    run_scenario(make_sweep(replicates=2), clean, workers=1, progress=False, plots=False)
    same_results(clean, out)
    before = (out / "exposures.csv").read_bytes()
    third = run_scenario(
        make_sweep(replicates=2), out, workers=2, resume=True, progress=False, plots=False
    )
    assert (third.skipped, third.ok) == (4, 4)
    assert (out / "exposures.csv").read_bytes() == before


def test_resume_after_a_kill_during_the_headers(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "exposures.csv").write_text("run_id,replicate,se")
    (out / "runs.csv").write_text("run_id,rep")
    summary = run_scenario(
        make_sweep(replicates=1), out, workers=1, resume=True, progress=False, plots=False
    )
    assert (summary.skipped, summary.ok) == (0, 2)
    run_scenario(
        make_sweep(replicates=1), tmp_path / "clean", workers=1, progress=False, plots=False
    )
    same_results(tmp_path / "clean", out)


def test_rows_written_a_column_at_a_time_read_back_as_their_cells():
    # format_run writes a run's rows column by column: csv must read back each value's cell
    import io

    import numpy as np

    from culture_sim.batch.cells import cell, csv_lines

    values = [None, 0, -3, 1.5, float("nan"), True, np.float64(0.1), np.int64(7), "a,b"]
    values += ['say "hi"', "two\nlines", " x ", "", (20, 20.5), {"b": 1, "a": [1, 2]}]
    columns = [values, values[::-1], [1.5] * len(values), [None] * len(values)]
    prefix = [3, "", "p,q"]
    text = csv_lines(prefix, columns)
    rows = list(csv.reader(io.StringIO(text)))
    assert len(rows) == len(values) and text.count("\n") == len(values)
    for k, row in enumerate(rows):
        want = [cell(v) for v in prefix] + [cell(col[k]) for col in columns]
        assert row == want


def test_a_runs_lines_are_written_chunk_by_chunk_never_as_one_text(monkeypatch, tmp_path):
    # a large run's csv text is as large as its records: the folder must write the chunks
    # as format_run makes them, count and hash them as one block, and a worker must still be
    # able to send the lines to the driver (pickled)
    import hashlib
    import pickle
    from types import SimpleNamespace

    from culture_sim.batch import formatting
    from culture_sim.batch.cells import csv_line
    from culture_sim.batch.folder import ResultsFolder
    from culture_sim.batch.layout import TableLayout
    from culture_sim.batch.repair import JOURNAL_NAME
    from culture_sim.model.rows import ColumnRows
    from culture_sim.scenario.build import RunRecords

    monkeypatch.setattr(formatting, "LINES_CHUNK", 3)
    n = 10
    cols = {"agent": [f"a{k % 4}" for k in range(n)], "exposure": list(range(n))}
    layout = TableLayout(swept=(), exposure_columns=("agent", "exposure"))
    spec = SimpleNamespace(run_id=2, replicate=0, seed=1, point={})
    out = formatting.format_run(spec, RunRecords(ColumnRows(cols), {}, None), layout, 0.0)
    ordered = sorted(zip(cols["agent"], cols["exposure"], strict=True))
    want = "".join(csv_line([2, 0, 1, None, a, e]) for a, e in ordered)
    assert not isinstance(out.exposures, str)  # not one text
    writes: list[bytes] = []
    folder = ResultsFolder(tmp_path / "out", layout)
    folder.open()
    real = folder._files["exposures"].write
    monkeypatch.setattr(
        folder._files["exposures"], "write", lambda b: writes.append(bytes(b)) or real(b)
    )
    folder.write(out)
    folder.close()
    assert [w.count(b"\n") for w in writes] == [3, 3, 3, 1]
    body = (tmp_path / "out" / "exposures.csv").read_text().split("\n", 1)[1]
    assert body == want
    entry = json.loads((tmp_path / "out" / JOURNAL_NAME).read_text())
    assert entry["exposures"] == [n, hashlib.sha256(want.encode()).hexdigest()]
    sent = pickle.loads(pickle.dumps(out))
    assert sent.exposures == want and str(sent.exposures) == want


def test_finalize_puts_the_runs_in_order_and_leaves_a_table_in_order_as_it_is(tmp_path):
    # the runs of a local sweep arrive in run_id order: its tables need no rewriting then
    from types import SimpleNamespace

    from culture_sim.batch import formatting
    from culture_sim.batch.folder import ResultsFolder
    from culture_sim.batch.layout import TableLayout
    from culture_sim.model.rows import ColumnRows
    from culture_sim.scenario.build import RunRecords

    layout = TableLayout(swept=(), exposure_columns=("agent", "exposure"))

    def output(run_id):
        spec = SimpleNamespace(run_id=run_id, replicate=0, seed=1, point={})
        rows = RunRecords(ColumnRows({"agent": ["a"], "exposure": [0]}), {}, None)
        return formatting.format_run(spec, rows, layout, 0.0)

    for order in ([0, 1, 2], [2, 0, 1]):
        folder = ResultsFolder(tmp_path / str(order), layout)
        folder.open()
        for run_id in order:
            folder.write(output(run_id))
        table = folder.file("exposures")
        written = table.stat().st_ino
        folder.finalize()
        assert [int(ln.split(",")[0]) for ln in table.read_text().splitlines()[1:]] == [0, 1, 2]
        assert (table.stat().st_ino == written) == (order == [0, 1, 2])


@pytest.mark.parametrize("chunk", [3, 65536])
def test_exposure_lines_from_columns_are_the_sorted_rows_lines(monkeypatch, chunk):
    # format_run reads a ColumnRows' columns (no dict per row) and writes chunk by chunk: the
    # text must be one csv line per row of the old sort (natural agent order, then exposure)
    import random
    from types import SimpleNamespace

    from culture_sim.batch import formatting
    from culture_sim.batch.cells import csv_line, natural_key
    from culture_sim.batch.layout import TableLayout
    from culture_sim.model.rows import ColumnRows
    from culture_sim.scenario.build import RunRecords

    monkeypatch.setattr(formatting, "LINES_CHUNK", chunk)
    rnd = random.Random(5)
    cells = [None, 0, -3, 1.5, float("nan"), 0.1 + 0.2, 1e-7, True, "a,b", 'q"', "20|20", 7]
    columns = ("agent", "exposure", "x", "y", "z")
    layout = TableLayout(swept=("alice.looseness",), exposure_columns=columns)
    spec = SimpleNamespace(run_id=4, replicate=0, seed=9, point={"alice.looseness": 0.1})
    for n in (0, 1, 7, 40):
        agents = [rnd.choice(["a2", "a10", "b", "a1", "m0", "m10"]) for _ in range(n)]
        cols = {"agent": agents, "exposure": [rnd.randrange(3) for _ in range(n)]}
        for c in ("x", "y"):  # "z" missing: empty cells
            cols[c] = [rnd.choice(cells) for _ in range(n)]
        dicts = [dict(zip(cols, vals, strict=True)) for vals in zip(*cols.values(), strict=True)]
        prefix = [4, 0, 9, None, 0.1]
        ordered = sorted(dicts, key=lambda r: (natural_key(r["agent"]), r["exposure"]))
        want = "".join(csv_line([*prefix, *(r.get(c) for c in columns)]) for r in ordered)
        for rows in (ColumnRows(cols), dicts):
            out = formatting.format_run(spec, RunRecords(rows, {}, None), layout, 0.0)
            assert out.exposures == want
