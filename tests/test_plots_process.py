"""The figures of a sweep drawn by a process forked before the runs (culture_sim.figures.process).

Each sweep runs in a fresh interpreter (a subprocess): the figure process is forked only from
a process that runs no other thread, and the point is what the driver imports.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import matplotlib.image
import numpy as np
import pytest
from test_run_imports import PAIR  # one demonstrator, one imitator, two short runs

from culture_sim.figures import core as plots

ROOT = Path(__file__).resolve().parent.parent
RING = ROOT / "scenarios" / "ring.yaml"

pytestmark = pytest.mark.skipif(
    not hasattr(os, "fork") or len(os.sched_getaffinity(0)) < 2,
    reason="the figure process needs fork and two cores",
)


def sweep(tmp_path, out, before="", plots=True, timeout=240):
    """Run ring.yaml (1 run x 2 exposures, serial) in a fresh interpreter; its report."""
    script = tmp_path / "sweep.py"
    script.write_text(
        textwrap.dedent(
            f"""
            import json, os, sys
            import culture_sim.figures.process

            culture_sim.figures.process.IDLE_CORES = float("-inf")  # fork even on a busy machine
            {textwrap.indent(textwrap.dedent(before), " " * 12).strip()}
            from culture_sim.batch.runner import run_scenario
            from culture_sim.scenario.load import load_scenario

            sc = load_scenario({str(RING)!r}, ["replicates=1", "exposures=2"])
            s = run_scenario(sc, {str(out)!r}, workers=1, progress=False, plots={plots!r})
            import multiprocessing
            print(json.dumps({{
                "matplotlib": "matplotlib" in sys.modules,
                "plot_error": s.plot_error,
                "figures": sorted(p.name for p in (s.out_dir / "figures").glob("*")),
                "children": len(multiprocessing.active_children()),
            }}))
            """
        )
    )
    env = dict(os.environ, PYTHONPATH=str(ROOT), PYTHONWARNINGS="ignore")
    r = subprocess.run(
        [sys.executable, str(script)], capture_output=True, text=True, env=env, timeout=timeout
    )
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout.strip().splitlines()[-1]), r.stderr


def test_the_figures_are_drawn_beside_the_runs_and_all_written_when_the_sweep_returns(tmp_path):
    out = tmp_path / "r"
    got, err = sweep(tmp_path, out)
    # the driver never imported matplotlib: a forked process drew the figures
    assert got["matplotlib"] is False, err
    assert got["plot_error"] is None and got["children"] == 0
    # the same files, with the same pixels, as drawing them in one process
    again = tmp_path / "again"
    shutil.copytree(out, again, ignore=shutil.ignore_patterns("figures"))
    expected = sorted(p.name for p in plots.plot_results(again))
    assert got["figures"] == expected and "traces.png" in expected
    for name in expected:
        a = matplotlib.image.imread(out / "figures" / name)
        b = matplotlib.image.imread(again / "figures" / name)
        assert np.array_equal(a, b), name


def test_a_figure_that_fails_in_the_figure_process_is_reported_and_the_others_drawn(tmp_path):
    before = """
        from culture_sim.figures.core import figure

        @figure("broken")
        def broken(res):
            raise ValueError("boom")
    """
    got, err = sweep(tmp_path, tmp_path / "r", before)
    assert got["matplotlib"] is False
    assert "culture-sim: figure 'broken' failed: ValueError: boom" in err
    assert got["plot_error"] is None
    assert "learning_curves.png" in got["figures"] and "broken.png" not in got["figures"]


def test_a_figure_process_that_dies_fails_the_figures_with_a_clear_message(tmp_path):
    before = """
        import culture_sim.figures.process as figures

        def die(conn, *args):
            os._exit(3)

        figures._serve = die
    """
    out = tmp_path / "r"
    got, err = sweep(tmp_path, out, before)
    assert got["plot_error"] == "the figure process ended (exit code 3) before drawing them"
    assert f"culture-sim: the figures of {out} could not be drawn: the figure process" in err
    assert got["figures"] == [] and got["children"] == 0
    assert (out / "exposures.csv").is_file()  # the tables stay


def test_no_figure_process_without_figures(tmp_path):
    before = """
        import culture_sim.figures.process as figures

        def never(content=None):
            raise AssertionError("a figure process was started")

        figures.start = never
    """
    got, _ = sweep(tmp_path, tmp_path / "r", before, plots=False)
    assert got["figures"] == [] and got["plot_error"] is None


def test_no_figure_process_on_a_busy_machine(monkeypatch):
    from culture_sim.figures import process as plots_process

    monkeypatch.setattr(os, "getloadavg", lambda: (50.0, 50.0, 50.0))
    monkeypatch.setattr(plots_process.threading, "active_count", lambda: 1)
    assert plots_process.can_start() is False
    assert plots_process._drawing_processes() == 1
    # a long sweep (10,000 arms x 3 exposures) still pays for it
    big = {"population": {"size": 10_000}, "exposures": 3, "ticks_per_exposure": 72}
    assert plots_process.can_start(big, 1) is True
    assert plots_process.can_start({**big, "population": {"size": 100}}, 20) is False
    monkeypatch.setattr(os, "getloadavg", lambda: (0.0, 0.0, 0.0))
    monkeypatch.setattr(plots_process, "_cores", lambda: 2)
    assert plots_process._drawing_processes() == 2


def _anon_at_fork(tmp_path, arms: int, exposures: int) -> float:
    """``culture-sim run`` of a population (a long sweep: its figure process is forked
    whatever the load): the anonymous memory (MB) the figure process holds once forked.

    The run itself is not made: the driver stops when its first run would start.
    """
    from benchmarks.cli import population_scenario
    from culture_sim.figures.process import forks_early
    from culture_sim.scenario.load import load_scenario

    sc = tmp_path / f"p{arms}.yaml"
    sc.write_text(population_scenario(arms, [[20, 20, 20], [12] * 5], exposures))
    assert forks_early(load_scenario(str(sc), check=False).model_dump(mode="json"), 1)
    record = tmp_path / f"anon{arms}"
    script = tmp_path / "held.py"
    script.write_text(
        textwrap.dedent(
            """
            import os, sys, time
            import culture_sim.figures.process as figures
            from culture_sim import cli
            from culture_sim.scenario import build

            scenario, out, record = sys.argv[1:]

            def held(*args):  # the figure process: what it holds, as it starts
                with open("/proc/self/status") as f:
                    anon = next(line.split()[1] for line in f if line.startswith("RssAnon:"))
                with open(record + ".part", "w") as f:
                    f.write(anon)
                os.rename(record + ".part", record)

            def stop(spec, **kw):  # the driver, at its first run: once the process has said
                end = time.monotonic() + 120
                while not os.path.exists(record) and time.monotonic() < end:
                    time.sleep(0.01)
                os._exit(0)

            figures._serve = held
            build.execute_run = stop
            cli.main(["run", scenario, "--out", out, "--workers", "1", "--quiet"])
            """
        )
    )
    env = dict(os.environ, PYTHONPATH=str(ROOT), PYTHONWARNINGS="ignore")
    cmd = [sys.executable, str(script), str(sc), str(tmp_path / f"out{arms}"), str(record)]
    r = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=240)
    assert r.returncode == 0 and record.exists(), r.stderr
    return int(record.read_text()) / 1024


def test_the_figure_process_does_not_hold_the_population_its_driver_builds(tmp_path):
    # both sweeps are long (1,000 arms x 14 exposures, 40,000 arms x 1): the process is
    # forked before the scenario's check builds the population (about 2 KB an arm, 80 MB
    # at 40,000 arms), so it holds no copy of it, and no more for the larger one
    small = _anon_at_fork(tmp_path, 1000, 14)
    large = _anon_at_fork(tmp_path, 40_000, 1)
    assert large - small < 20, (small, large)


def test_a_long_sweep_that_fails_its_check_ends_its_figure_process_and_writes_nothing(tmp_path):
    from benchmarks.cli import population_scenario

    sc = tmp_path / "p.yaml"
    sc.write_text(population_scenario(10_000, [[20, 20, 20]], 3))
    out = tmp_path / "r"
    script = textwrap.dedent(
        """
        import json, multiprocessing, sys
        import culture_sim.figures.process as figures
        from culture_sim import cli

        started = []
        start = figures.start

        def counted(*a, **k):
            started.append(start(*a, **k))
            return started[-1]

        figures.start = counted
        # no arm observes another: the check (which builds the population) refuses it
        code = cli.main(["run", sys.argv[1], "--set", "graph.params.k=0", "--out", sys.argv[2]])
        print(json.dumps({
            "code": code,
            "forked": [s is not None for s in started],
            "children": len(multiprocessing.active_children()),
        }))
        """
    )
    env = dict(os.environ, PYTHONPATH=str(ROOT), PYTHONWARNINGS="ignore")
    r = subprocess.run(
        [sys.executable, "-c", script, str(sc), str(out)],
        capture_output=True,
        text=True,
        env=env,
        timeout=240,
    )
    got = json.loads(r.stdout.strip().splitlines()[-1])
    # forked before the check (a long sweep), ended once it failed
    assert got == {"code": 2, "forked": [True], "children": 0}, r.stderr
    assert f"{sc}: graph: expected an in-edge for imitator" in r.stderr
    assert "Traceback" not in r.stderr and not out.exists()


def pair_sweep(tmp_path, out, then: str):
    """Run PAIR in a fresh interpreter with the figure process forced on; its report.

    The figure process marks ``tmp_path/ahead`` once it has drawn ahead (with the names it
    drew) and ``tmp_path/used`` with the names ``plot_results`` took from them; the
    sweep's second run waits for the first mark, then does ``then`` (Python, ``spec`` in
    scope). ``TMPDIR`` is ``tmp_path/tmp``.
    """
    scenario = tmp_path / "pair.yaml"
    scenario.write_text(PAIR)
    (tmp_path / "tmp").mkdir()
    script = tmp_path / "sweep.py"
    script.write_text(
        textwrap.dedent(
            f"""
            import json, os, signal, sys, time
            from pathlib import Path
            import culture_sim.figures.process
            from culture_sim.figures import core as plots

            culture_sim.figures.process.IDLE_CORES = float("-inf")  # fork even on a busy machine
            here = Path({str(tmp_path)!r})
            real_ahead, real_for = plots.draw_ahead, plots.Ahead.figures_for

            def draw_ahead(*args, **kwargs):
                got = real_ahead(*args, **kwargs)
                (here / "ahead").write_text(json.dumps(sorted(got.pngs)))
                return got

            def figures_for(self, res):
                got = real_for(self, res)
                (here / "used").write_text(json.dumps(None if got is None else sorted(got)))
                return got

            plots.draw_ahead, plots.Ahead.figures_for = draw_ahead, figures_for
            from culture_sim.batch.runner import run_scenario
            from culture_sim.scenario.build import execute_run
            from culture_sim.scenario.load import load_scenario

            def run(spec):
                if spec.replicate == 1:  # the first run is done: wait for the figures ahead
                    for _ in range(600):
                        if (here / "ahead").exists():
                            break
                        time.sleep(0.1)
                    {then}
                return execute_run(spec)

            try:
                s = run_scenario(
                    load_scenario({str(scenario)!r}), {str(out)!r}, workers=1,
                    progress=False, run_fn=run,
                )
                error = s.plot_error
            except BaseException as e:  # RunInterrupted
                error = type(e).__name__
            print(json.dumps({{"error": error}}))
            """
        )
    )
    env = dict(
        os.environ, PYTHONPATH=str(ROOT), PYTHONWARNINGS="ignore", TMPDIR=str(tmp_path / "tmp")
    )
    r = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, env=env)
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout.strip().splitlines()[-1]), r.stderr


def test_first_run_figures_drawn_while_the_runs_go_are_the_bytes_drawn_afterwards(tmp_path):
    out = tmp_path / "r"
    got, err = pair_sweep(tmp_path, out, "pass")
    assert got["error"] is None, err
    first_run = ["diffusion_graph", "network", "traces"]
    assert json.loads((tmp_path / "ahead").read_text()) == first_run
    assert json.loads((tmp_path / "used").read_text()) == first_run
    again = tmp_path / "again"
    shutil.copytree(out, again, ignore=shutil.ignore_patterns("figures"))
    expected = sorted(p.name for p in plots.plot_results(again))
    assert sorted(p.name for p in (out / "figures").iterdir()) == expected
    for name in expected:
        assert (out / "figures" / name).read_bytes() == (again / "figures" / name).read_bytes()
    assert list((tmp_path / "tmp").iterdir()) == []  # the replay's one-run folder is gone


def test_a_stopped_sweep_leaves_no_figure_drawn_ahead(tmp_path):
    out = tmp_path / "r"
    got, err = pair_sweep(tmp_path, out, "os.kill(os.getpid(), signal.SIGINT); time.sleep(5)")
    assert got["error"] == "RunInterrupted", err
    assert json.loads((tmp_path / "ahead").read_text()) != []  # they were drawn
    assert not (out / "figures").exists()
    assert [p.name for p in out.rglob("*.png*")] == []
    assert not (tmp_path / "used").exists()
    assert list((tmp_path / "tmp").iterdir()) == []


class _Conn:
    """The figure process's end of the pipe, for a driver that asks ``after`` polls."""

    def __init__(self, out, after: int):
        self.out, self.after, self.sent = out, after, []

    def poll(self):
        self.after -= 1
        return self.after < 0

    def recv(self):
        return ("draw", str(self.out), 1)

    def send(self, msg):
        self.sent.append(msg)


@pytest.mark.parametrize("asked", [True, False])
def test_the_warm_up_drawing_is_made_only_while_the_driver_has_not_asked(
    tmp_path, monkeypatch, asked
):
    # matplotlib's first drawing (fonts) readies a waiting process; when the folder is
    # already there it would only delay the figures, whose drawing loads the fonts anyway
    from culture_sim.figures import process as plots_process

    calls = []
    monkeypatch.setattr(plots_process.signal, "signal", lambda *a: None)  # not pytest's
    monkeypatch.setattr(plots, "first_draw", lambda: calls.append("first_draw"))
    monkeypatch.setattr(plots, "plot_results", lambda out, **kw: calls.append("plot"))
    conn = _Conn(tmp_path, 0 if asked else 10)
    plots_process._serve(conn, [], None)
    assert calls == (["plot"] if asked else ["first_draw", "plot"])
    assert conn.sent == [None]


def test_figures_drawn_without_the_warm_up_are_the_bytes_drawn_in_one_process(tmp_path):
    out = tmp_path / "r"
    before = f"""
        import time
        from pathlib import Path
        from culture_sim.figures import core as plots

        real_imports, real_first = plots.import_figure_modules, plots.first_draw
        manifest = Path({str(out / "manifest.json")!r})

        def late_imports():  # ready only once the driver has asked for the figures
            real_imports()
            for _ in range(600):
                if manifest.exists() and '"complete"' in manifest.read_text():
                    break
                time.sleep(0.1)
            time.sleep(0.5)

        def first_draw():
            Path({str(tmp_path / "first_draw")!r}).write_text("")
            real_first()

        plots.import_figure_modules, plots.first_draw = late_imports, first_draw
    """
    got, err = sweep(tmp_path, out, before)
    assert got["plot_error"] is None and got["matplotlib"] is False, err
    assert not (tmp_path / "first_draw").exists()
    again = tmp_path / "again"
    shutil.copytree(out, again, ignore=shutil.ignore_patterns("figures"))
    expected = sorted(p.name for p in plots.plot_results(again))
    assert got["figures"] == expected and "traces.png" in expected
    for name in expected:
        assert (out / "figures" / name).read_bytes() == (again / "figures" / name).read_bytes()
