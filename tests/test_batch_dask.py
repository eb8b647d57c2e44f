"""The batch runner on Dask: a LocalCluster, and an external cluster started by the test.

Everything binds to 127.0.0.1 without dashboards; the processes the tests start are stopped by
pid in ``finally`` blocks and fixtures.
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from batch_fake import make_sweep, read_rows, same_results, small_scenario

from culture_sim import run_scenario

distributed = pytest.importorskip("distributed")
import dask  # noqa: E402 - after the skip

TESTS = Path(__file__).parent
ENV = {**os.environ, "PYTHONPATH": os.pathsep.join([str(TESTS), os.environ.get("PYTHONPATH", "")])}
#: the ``dask`` command of this Python's environment, found on ``PATH`` or not
DASK = [sys.executable, "-m", "dask"]

pytestmark = pytest.mark.timeout(600)

KILL_SCENARIO = """\
name: batch-kill
seed: 5
replicates: 10
exposures: 20
agents:
  - {id: model0, lengths: [20, 20, 20], behaviour: paper.b}
  - {id: imitator0, lengths: [30, 30]}
  - {id: imitator1, lengths: [20, 20, 20]}
graph: {kind: chain}
sweep:
  alice.looseness: [0.0, 0.1]
output: {ticks: false, figures: false}
"""


@pytest.fixture(scope="module")
def local_cluster():
    cluster = distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
    )
    try:
        yield cluster
    finally:
        cluster.close()


def test_local_cluster_writes_the_bytes_of_a_serial_run(tmp_path, local_cluster):
    scen = small_scenario(tmp_path / "s.yaml", replicates=3)
    serial = run_scenario(scen, tmp_path / "serial", workers=1, progress=False, plots=False)
    pool = run_scenario(scen, tmp_path / "pool", workers=2, progress=False, plots=False)
    dask = run_scenario(
        scen,
        tmp_path / "dask",
        scheduler=local_cluster.scheduler_address,
        progress=False,
        plots=False,
    )
    assert serial.ok == pool.ok == dask.ok == 6
    assert dask.engine == {"kind": "dask", "address": local_cluster.scheduler_address}
    same_results(tmp_path / "serial", tmp_path / "pool", ticks=True)
    same_results(tmp_path / "serial", tmp_path / "dask", ticks=True)
    manifest = json.loads((tmp_path / "dask" / "manifest.json").read_text())
    assert manifest["engine"]["kind"] == "dask"


def test_dask_executor_failures_and_worker_deaths(tmp_path):
    # run 1 raises; run 4 kills its worker once (Dask reruns it elsewhere); run 3 kills every
    # worker that runs it until the scheduler gives up on it (allowed-failures, 1 here to keep
    # the test short: Dask then also blames runs that shared the dying workers, which the
    # runner tries again alone)
    sweep = make_sweep(
        replicates=4, hooks={1: "fail", 3: "die", 4: "die-once"}, marker_dir=str(tmp_path)
    )
    with (
        dask.config.set({"distributed.scheduler.allowed-failures": 1}),
        distributed.LocalCluster(
            n_workers=2,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=None,
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        summary = run_scenario(
            sweep,
            tmp_path / "out",
            executor=client.get_executor(pure=False),
            progress=False,
            plots=False,
        )
    assert summary.exit_code == 1
    rows = read_rows(tmp_path / "out" / "runs.csv")
    head = rows[0]
    status = {int(r[0]): (r[head.index("status")], r[head.index("message")]) for r in rows[1:]}
    assert sorted(status) == list(range(8))
    assert status[1] == ("failed", "RuntimeError: run 1 was told to fail, with a two-line message")
    assert status[3][0] == "failed" and status[3][1].startswith("WorkerDied")
    assert (tmp_path / "died-4").exists()
    assert all(status[k][0] == "ok" for k in (0, 2, 4, 5, 6, 7))
    clean = tmp_path / "clean"
    run_scenario(make_sweep(replicates=4), clean, workers=1, progress=False, plots=False)
    want = [r for r in read_rows(clean / "exposures.csv") if r[0] not in ("1", "3")]
    assert read_rows(tmp_path / "out" / "exposures.csv") == want


# --- an external cluster, the CLI killed and resumed --------------------------------------------
def _start(cmd, log):
    return subprocess.Popen(
        cmd, stdout=log, stderr=subprocess.STDOUT, env=ENV, start_new_session=True
    )


def _stop(proc):
    """Stop a process we started, and its children (its own session), by its pid."""
    if proc.poll() is None:
        try:
            os.killpg(proc.pid, signal.SIGTERM)
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=20)
        except ProcessLookupError:
            pass


@pytest.fixture()
def external_cluster(tmp_path):
    """``dask scheduler`` and ``dask worker`` (2 processes) on 127.0.0.1; yields the address."""
    with _external_cluster(tmp_path) as (address, _):
        yield address


@contextlib.contextmanager
def _external_cluster(tmp_path):
    """Start the cluster of :func:`external_cluster`; yield its address and scheduler process."""
    sched_file = tmp_path / "scheduler.json"
    log = open(tmp_path / "cluster.log", "wb")  # noqa: SIM115 - closed below
    procs = []
    try:
        # --dashboard-address: the HTTP server (health, metrics) runs even without dashboard
        procs.append(
            _start(
                [
                    *DASK,
                    "scheduler",
                    "--host",
                    "127.0.0.1",
                    "--port",
                    "0",
                    "--no-dashboard",
                    "--dashboard-address",
                    "127.0.0.1:0",
                    "--scheduler-file",
                    str(sched_file),
                ],
                log,
            )
        )
        deadline = time.monotonic() + 120
        address = None
        while address is None and time.monotonic() < deadline:
            try:
                address = json.loads(sched_file.read_text())["address"]
            except (OSError, ValueError, KeyError):  # not written yet, or half
                time.sleep(0.1)
        assert address, "the scheduler did not start"
        procs.append(
            _start(
                [
                    *DASK,
                    "worker",
                    "--scheduler-file",
                    str(sched_file),
                    "--host",
                    "127.0.0.1",
                    "--nworkers",
                    "2",
                    "--nthreads",
                    "1",
                    "--no-dashboard",
                    "--dashboard-address",
                    "127.0.0.1:0",
                ],
                log,
            )
        )
        with distributed.Client(address, timeout="30s") as c:
            c.wait_for_workers(2, timeout=60)
        yield address, procs[0]
    finally:
        for p in reversed(procs):
            _stop(p)
        log.close()


def test_external_cluster_cli_killed_then_resumed(tmp_path, external_cluster):
    scen = tmp_path / "kill.yaml"
    scen.write_text(KILL_SCENARIO)
    out = tmp_path / "out"
    cmd = [
        sys.executable,
        "-m",
        "culture_sim",
        "run",
        str(scen),
        "--out",
        str(out),
        "--scheduler",
        external_cluster,
        "--quiet",
    ]
    driver = subprocess.Popen(
        cmd, env=ENV, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True
    )
    runs = out / "runs.csv"
    try:
        deadline = time.monotonic() + 400
        while time.monotonic() < deadline and driver.poll() is None:
            if runs.exists() and runs.read_text().count("\n") >= 4:  # header + 3 runs
                break
            time.sleep(0.005)
        assert driver.poll() is None, "the sweep ended before it could be killed"
        driver.send_signal(signal.SIGKILL)
        driver.wait(timeout=30)
    finally:
        if driver.poll() is None:
            driver.kill()
            driver.wait(timeout=30)
    before = [int(r[0]) for r in read_rows(runs)[1:]]
    assert 3 <= len(before) < 20, before
    assert (out / "manifest.json").exists()

    again = subprocess.run(cmd + ["--resume"], env=ENV, capture_output=True, text=True, timeout=300)
    assert again.returncode == 0, again.stderr
    assert [int(r[0]) for r in read_rows(runs)[1:]] == list(range(20))  # each run once
    ref = run_scenario(scen, tmp_path / "ref", workers=1, progress=False, plots=False)
    assert ref.ok == 20
    same_results(tmp_path / "ref", out)
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["status"] == "complete" and len(manifest["resumed"]) == 1
    assert manifest["engine"] == {
        "kind": "dask",
        "address": external_cluster,
        "model": {"requested": "auto", "used": "fast"},
    }


def _sweep_until(cmd, runs, n, env=ENV):
    """Start the CLI ``cmd``; return it once ``runs`` (runs.csv) holds ``n`` runs."""
    driver = subprocess.Popen(
        cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True
    )
    deadline = time.monotonic() + 400
    while time.monotonic() < deadline and driver.poll() is None:
        if runs.exists() and runs.read_text().count("\n") >= n + 1:
            return driver
        time.sleep(0.005)
    _stop(driver)
    raise AssertionError(f"the sweep ended or stalled before {n} runs: {driver.returncode}")


def test_scheduler_death_mid_sweep_keeps_the_runs_and_says_how_to_resume(tmp_path):
    # the scheduler is killed (SIGKILL, by its pid) while the CLI drives a sweep on it
    scen = tmp_path / "kill.yaml"
    scen.write_text(KILL_SCENARIO)
    out = tmp_path / "out"
    runs = out / "runs.csv"
    with _external_cluster(tmp_path) as (address, scheduler):
        cmd = [sys.executable, "-m", "culture_sim", "run", str(scen), "--out", str(out)]
        driver = _sweep_until(cmd + ["--scheduler", address, "--quiet"], runs, 3)
        try:
            os.kill(scheduler.pid, signal.SIGKILL)
            _, err = driver.communicate(timeout=120)  # no hang: the runner notices the loss
        finally:
            _stop(driver)
    err = err.decode()
    assert driver.returncode == 4, err
    assert address in err and "--resume" in err and str(out) in err
    assert "Traceback" not in err and "ClosedClientError" not in err
    kept = read_rows(runs)
    head = kept[0]
    assert 3 <= len(kept) - 1 < 20
    # the runs lost with the scheduler are not recorded as failed: they run again on resume
    assert {r[head.index("status")] for r in kept[1:]} == {"ok"}, kept
    assert f"{len(kept) - 1} of 20 runs" in err
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["status"] == "interrupted" and manifest["runs"]["done"] == len(kept) - 1
    again = subprocess.run(cmd + ["--resume", "--workers", "1", "--quiet"], env=ENV, timeout=300)
    assert again.returncode == 0
    run_scenario(scen, tmp_path / "ref", workers=1, progress=False, plots=False)
    same_results(tmp_path / "ref", out)


def test_run_timeout_on_dask_marks_a_stuck_run_failed_and_goes_on(tmp_path):
    from batch_fake import hang_run

    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
    ) as cluster:
        before = set(cluster.scheduler_info["workers"])
        t0 = time.monotonic()
        summary = run_scenario(
            make_sweep(replicates=2),
            tmp_path / "out",
            scheduler=cluster.scheduler_address,
            run_fn=hang_run,
            run_timeout=5,
            progress=False,
            plots=False,
        )
        assert time.monotonic() - t0 < 300  # run 0 sleeps for an hour
        with distributed.Client(cluster) as c:  # the stuck worker was restarted, not lost
            c.wait_for_workers(2, timeout=120)
            after = set(c.scheduler_info()["workers"])
    # the stuck worker was restarted (under load its neighbour may be too): two workers again
    assert len(before) == len(after) == 2 and len(before & after) <= 1
    assert (summary.ok, summary.failed) == (3, 1)
    rows = read_rows(tmp_path / "out" / "runs.csv")
    status = {r[0]: (r[rows[0].index("status")], r[rows[0].index("message")]) for r in rows[1:]}
    assert status["0"][0] == "failed" and status["0"][1].startswith("TimedOut")
    assert "5 s" in status["0"][1]
    assert all(status[k][0] == "ok" for k in ("1", "2", "3"))
