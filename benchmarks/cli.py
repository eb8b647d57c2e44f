"""What ``culture-sim`` costs a user: the workloads of issue 17, through the command line.

Every figure is measured by running ``python -m culture_sim ...`` in a child process with the
default outputs (exposures.csv, runs.csv, manifest.json, figures/), and the median start-up
time of ``culture-sim validate`` on the same scenario subtracted ("all in, start-up
excluded"). Peak memory is the child's maximum resident set (``wait4``). Each figure is the
median over its repeats with the min-max spread beside it.

- **W1-CLI** the §7.1 setting (one demonstrator, one ``[20,20,20]`` imitator, pattern (c),
  1/2 action + 1/2 state, synchronised): 20 runs x 100 exposures, loose (tau = 0.1) and
  proprioceptive, ``--workers 1``; microseconds per imitator step, fast against reference
  (the reference runs fewer replicates: its cost per step does not depend on them).
- **W2-CLI** 10,000 arms (3, 4 and 5 joints, alternating) on a Watts-Strogatz graph (k=4,
  p=0.1, mutual observation), 5 demonstrators on pattern (c), action metric, tau = 0.1,
  3 exposures, measures and figures on, ``--workers 1``: agent-steps per second and peak RSS.
- **W3-CLI** W2 at 100,000 arms with two embodiments (3 and 5 joints); ``--huge`` adds
  1,000,000 arms (time and peak memory; stopped, and reported as failed, once its resident
  memory passes 8 GB, so that it cannot push a shared machine into swap). ``--only
  W3-CLI-1e6`` runs that one alone (one ``validate``, one run with the default outputs).
- **figures** what drawing the figures adds to a W2-CLI / W3-CLI run (``run`` against
  ``run --no-plots``, alternated), and ``culture-sim plot`` of the folder on its own.
- **reproduce** ``culture-sim reproduce`` (default settings).
- **pool** ``scenarios/sweep.yaml`` with 1 .. 20 runs on the default pool against
  ``--workers 1``; **pool_long** the same with 1,000 exposures per run: where the pool starts
  to pay.
"""

from __future__ import annotations

import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent

W1_RUNS, W1_EXPOSURES, W1_REFERENCE_RUNS = 20, 100, 2
W2_ARMS, W3_ARMS, HUGE_ARMS, POP_EXPOSURES = 10_000, 100_000, 1_000_000, 3
#: The 10^6-arm run's memory target: the run is stopped beyond it.
HUGE_MEMORY_MB = 8192
POOL_RUNS = (1, 2, 4, 10, 20)
#: Exposures of the pool series with longer runs (a run of a second or so, where a pool pays).
POOL_LONG_EXPOSURES = 1000

#: The §7.1 settings of W1-CLI (the ALICE values besides the metric and synchronisation).
W1_SETTINGS = {
    "loose": {"looseness": 0.1, "proprioception": "false"},
    "proprioceptive": {"looseness": 0.1, "proprioception": "true"},
}


def _spread(xs: list[float]) -> dict:
    return {"median": float(statistics.median(xs)), "min": min(xs), "max": max(xs), "n": len(xs)}


def w1_scenario(setting: str, runs: int) -> str:
    """The §7.1 scenario of W1-CLI (``setting``: loose or proprioceptive)."""
    values = "".join(f"  {k}: {v}\n" for k, v in W1_SETTINGS[setting].items())
    return f"""name: w1-cli-{setting}
seed: 71
replicates: {runs}
exposures: {W1_EXPOSURES}
agents:
  - {{id: model0, lengths: [20, 20, 20], behaviour: paper.c}}
  - {{id: imitator, lengths: [20, 20, 20]}}
graph: {{kind: edges, edges: [[model0, imitator]]}}
alice:
  metric: {{action: 1, state: 1, effect: 0}}
  synchronize: true
  proposals: 1
  generator: random
{values}"""


def population_scenario(size: int, embodiments: list[list[int]], exposures: int) -> str:
    """W2/W3-CLI: a Watts-Strogatz population with 5 evenly spaced demonstrators."""
    emb = "\n".join(f"    - {{lengths: {e}, share: 1}}" for e in embodiments)
    demos = "\n".join(
        f"    - {{node: {size * k // 5}, behaviour: paper.c, lengths: [20, 20, 20]}}"
        for k in range(5)
    )
    return f"""name: population-{size}
seed: 1
replicates: 1
exposures: {exposures}
population:
  size: {size}
  embodiments:
{emb}
  assign: alternate
  demonstrators:
{demos}
graph:
  kind: generator
  name: watts_strogatz_graph
  params: {{k: 4, p: 0.1}}
alice:
  metric: {{action: 1}}
  looseness: 0.1
"""


class MemoryLimitExceeded(RuntimeError):
    """A child's resident memory went over the limit it was given: it was stopped."""


def _rss_mb(pid: int) -> float:
    """Resident memory of process ``pid`` now (MB; 0 once it has gone)."""
    try:
        with open(f"/proc/{pid}/status") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) / 1024
    except OSError:
        pass
    return 0.0


def _limit_address_space(mb: float):
    """A ``preexec_fn`` capping the child's address space at ``mb`` (allocations fail)."""
    import resource

    def limit():
        b = int(mb * 2**20)
        resource.setrlimit(resource.RLIMIT_AS, (b, b))

    return limit


def _child(args: list[str], timeout: float = 7200, memory_mb: float | None = None) -> dict:
    """Run ``python -m culture_sim ARGS``: wall seconds, peak RSS (MB), exit code.

    ``memory_mb``: stop the child (:class:`MemoryLimitExceeded`) once its resident memory
    passes this, rather than let it push the shared machine into swap; its address space is
    also capped at three times as much, a bound the kernel enforces even between two polls.
    """
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    w = time.perf_counter()
    p = subprocess.Popen(
        [sys.executable, "-m", "culture_sim", *args],
        cwd=ROOT,
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        preexec_fn=None if memory_mb is None else _limit_address_space(3 * memory_mb),
    )
    deadline = time.monotonic() + timeout
    seen = 0.0
    while True:
        pid, status, usage = os.wait4(p.pid, os.WNOHANG)
        if pid:
            break
        if time.monotonic() > deadline:
            p.kill()
            p.wait()
            raise TimeoutError(f"culture-sim {' '.join(args)} took over {timeout} s")
        if memory_mb is not None:
            seen = max(seen, _rss_mb(p.pid))
            if seen > memory_mb:
                p.kill()
                p.wait()
                raise MemoryLimitExceeded(
                    f"culture-sim {' '.join(args)}: resident memory passed {memory_mb:.0f} MB "
                    f"after {time.perf_counter() - w:.1f} s; stopped"
                )
        time.sleep(0.02)
    wall = time.perf_counter() - w
    err = p.stderr.read().decode(errors="replace") if p.stderr else ""
    p.stderr.close()
    rc = os.waitstatus_to_exitcode(status)
    if rc and memory_mb is not None and "MemoryError" in err:
        raise MemoryLimitExceeded(
            f"culture-sim {' '.join(args)}: out of its {3 * memory_mb:.0f} MB address space "
            f"after {wall:.1f} s (resident {seen:.0f} MB at the last look)"
        )
    if rc:
        raise RuntimeError(f"culture-sim {' '.join(args)} exited {rc}: {err[-2000:]}")
    return {
        "wall_s": wall,
        "peak_rss_mb": usage.ru_maxrss / 1024,
        "cpu_s": usage.ru_utime + usage.ru_stime,
    }


def _startup(scenario: Path, repeats: int) -> list[float]:
    return [_child(["validate", str(scenario)])["wall_s"] for _ in range(repeats)]


def _run(scenario: Path, out: Path, *extra: str, memory_mb: float | None = None) -> dict:
    if out.exists():
        shutil.rmtree(out)
    return _child(["run", str(scenario), "--out", str(out), "--quiet", *extra], memory_mb=memory_mb)


def _ticks(scenario: Path) -> tuple[int, int]:
    """``(agents, ticks)`` of the scenario's first run (its model built, not run)."""
    from culture_sim.scenario import load_scenario
    from culture_sim.scenario.build import build_model, expand_runs

    spec = expand_runs(load_scenario(str(scenario)))[0]
    model = build_model(spec)
    return model.n_agents, model.total_ticks


def bench_w1_cli(tmp: Path, repeats: int) -> dict:
    """W1-CLI: us per imitator step all in, fast and reference, in the same run."""
    out = {}
    for setting in W1_SETTINGS:
        fast_sc, ref_sc = tmp / f"w1-{setting}.yaml", tmp / f"w1-{setting}-ref.yaml"
        fast_sc.write_text(w1_scenario(setting, W1_RUNS))
        ref_sc.write_text(w1_scenario(setting, W1_REFERENCE_RUNS))
        _, ticks = _ticks(fast_sc)
        steps = ticks - 1  # the imitator starts one tick after the demonstrator
        per = {"fast": [], "reference": [], "startup": []}
        for _ in range(repeats):
            per["startup"].append(_startup(fast_sc, 1)[0])
            f = _run(fast_sc, tmp / "w1", "--workers", "1", "--set", "engine=fast")
            per["fast"].append(f["wall_s"])
            r = _run(ref_sc, tmp / "w1", "--workers", "1", "--set", "engine=reference")
            per["reference"].append(r["wall_s"])
        start = statistics.median(per["startup"])
        fast_us = [(t - start) / (W1_RUNS * steps) * 1e6 for t in per["fast"]]
        ref_us = [(t - start) / (W1_REFERENCE_RUNS * steps) * 1e6 for t in per["reference"]]
        out[setting] = {
            "runs": W1_RUNS,
            "reference_runs": W1_REFERENCE_RUNS,
            "exposures": W1_EXPOSURES,
            "imitator_steps_per_run": steps,
            "startup_s": _spread(per["startup"]),
            "fast_run_s": _spread(per["fast"]),
            "reference_run_s": _spread(per["reference"]),
            "fast_us_per_step": _spread(fast_us),
            "reference_us_per_step": _spread(ref_us),
            "speedup": _spread([r / f for r, f in zip(ref_us, fast_us, strict=True)]),
        }
    return out


def _population(
    tmp: Path, name: str, size: int, embodiments, repeats: int, memory_mb: float | None = None
) -> dict:
    """One population workload: ``run`` with the default outputs, and again with ``--no-plots``.

    ``figures_s`` is what drawing the figures adds to a run (the run against the same run
    with ``--no-plots``, alternated, pair by pair); ``plot_s`` is ``culture-sim plot`` of the
    folder on its own, start-up included. ``memory_mb``: the runs are stopped beyond it (the
    figure then says so instead of a time).
    """
    sc = tmp / f"{name}.yaml"
    sc.write_text(population_scenario(size, embodiments, POP_EXPOSURES))
    agents, ticks = _ticks(sc) if size <= W3_ARMS else (size, None)
    start = _startup(sc, 1 if memory_mb is not None else max(2, repeats))  # (huge: minutes)
    s0 = statistics.median(start)
    fig = {
        "arms": size,
        "exposures": POP_EXPOSURES,
        "embodiments": embodiments,
        "ticks": ticks,
        "startup_s": _spread(start),
    }
    runs, bare, plots = [], [], []
    folder = tmp / name
    try:
        for _ in range(repeats):
            runs.append(_run(sc, folder, "--workers", "1", memory_mb=memory_mb))
            plots.append(_child(["plot", str(folder)]))
            if memory_mb is None:  # (a huge run is made once, with its figures)
                bare.append(_run(sc, folder, "--workers", "1", "--no-plots"))
    except MemoryLimitExceeded as e:
        fig["failed"] = str(e)
        fig["memory_limit_mb"] = memory_mb
        return fig
    fig["run_s"] = _spread([r["wall_s"] for r in runs])
    fig["peak_rss_mb"] = _spread([r["peak_rss_mb"] for r in runs])
    fig["plot_s"] = _spread([p["wall_s"] for p in plots])
    fig["plot_peak_rss_mb"] = _spread([p["peak_rss_mb"] for p in plots])
    if bare:
        fig["run_no_plots_s"] = _spread([r["wall_s"] for r in bare])
        fig["no_plots_peak_rss_mb"] = _spread([r["peak_rss_mb"] for r in bare])
        fig["figures_s"] = _spread(
            [r["wall_s"] - b["wall_s"] for r, b in zip(runs, bare, strict=True)]
        )
    if ticks is None:  # not built beforehand (its memory): the run's own count
        ticks = _ticks_of_folder(folder)
        fig["ticks"] = ticks
    if ticks is not None:
        steps = agents * ticks
        fig["agent_steps"] = steps
        fig["agent_steps_per_s"] = _spread([steps / (r["wall_s"] - s0) for r in runs])
    return fig


def _ticks_of_folder(folder: Path) -> int | None:
    """The ticks of a finished population run, from its ``exposures.csv`` (no model built).

    An imitator at distance ``d`` from the nearest demonstrator starts ``d`` ticks late (one
    tick per level), so the run lasts the farthest distance plus its exposures' windows.
    """
    import csv

    from culture_sim.rabit.behaviour import resolve_behaviour

    path = folder / "exposures.csv"
    if not path.exists():
        return None
    with open(path, newline="") as f:
        far = max((int(r["distance"] or 0) for r in csv.DictReader(f)), default=0)
    return far + POP_EXPOSURES * len(resolve_behaviour("paper.c"))


def bench_population_cli(tmp: Path, only: set[str], repeats: int, huge: bool) -> dict:
    """W2-CLI and W3-CLI (and the 10^6-arm run with ``huge``)."""
    out = {}
    if "W2-CLI" in only:
        embodiments = [[20, 20, 20], [15] * 4, [12] * 5]
        out["W2-CLI"] = _population(tmp, "w2", W2_ARMS, embodiments, repeats)
    two = [[20, 20, 20], [12] * 5]
    if "W3-CLI" in only:
        out["W3-CLI"] = _population(tmp, "w3", W3_ARMS, two, max(1, repeats // 2))
    if huge and "W3-CLI" in only or "W3-CLI-1E6" in only:
        # stopped past HUGE_MEMORY_MB rather than swap the machine
        out["W3-CLI-1e6"] = _population(tmp, "w3huge", HUGE_ARMS, two, 1, HUGE_MEMORY_MB)
    return out


def bench_reproduce(tmp: Path, repeats: int) -> dict:
    """``culture-sim reproduce`` (defaults) wall time."""
    times = []
    for _ in range(repeats):
        out = tmp / "reproduce"
        if out.exists():
            shutil.rmtree(out)
        docs = tmp / "reproduction-docs"  # not the repository's docs/
        times.append(_child(["reproduce", "--out", str(out), "--docs", str(docs)])["wall_s"])
    return {"wall_s": _spread(times)}


def bench_pool(tmp: Path, repeats: int, exposures: int | None = None) -> dict:
    """``scenarios/sweep.yaml`` with N runs: the default pool against ``--workers 1``.

    ``exposures``: instead of the file's 10 (longer runs, where the pool pays).
    """
    out = {}
    sweep = ROOT / "scenarios" / "sweep.yaml"
    for n in POOL_RUNS:
        per = {"default": [], "workers_1": []}
        # replicates per sweep point: the sweep has two points
        reps = max(1, n // 2)
        extra = ["--set", f"replicates={reps}"] + (
            ["--set", "sweep.alice.looseness=[0.1]"] if n == 1 else []
        )
        if exposures is not None:
            extra += ["--set", f"exposures={exposures}"]
        for _ in range(repeats):
            per["workers_1"].append(_run(sweep, tmp / "pool", "--workers", "1", *extra)["wall_s"])
            per["default"].append(_run(sweep, tmp / "pool", *extra)["wall_s"])
        d, s = statistics.median(per["default"]), statistics.median(per["workers_1"])
        out[str(n)] = {
            "runs": n,
            "exposures": exposures or 10,
            "default_s": _spread(per["default"]),
            "workers_1_s": _spread(per["workers_1"]),
            "default_over_workers_1": d / s,
        }
    return out


def run_all(only: set[str], repeats: int, huge: bool = False) -> dict:
    """The CLI workloads named in ``only`` (W1-CLI, POP, FIGURES, REPRODUCE, POOL)."""
    res = {}
    with tempfile.TemporaryDirectory(prefix="culture-sim-bench-") as d:
        tmp = Path(d)
        # compile / load the kernels once, outside every timing
        warm = tmp / "warm.yaml"
        warm.write_text(w1_scenario("loose", 1))
        _run(warm, tmp / "warm", "--workers", "1")
        if "W1-CLI" in only:
            res["W1-CLI"] = bench_w1_cli(tmp, repeats)
        if only & {"W2-CLI", "W3-CLI", "W3-CLI-1E6"}:
            res.update(bench_population_cli(tmp, only, repeats, huge))
        if "POOL" in only:
            res["pool"] = bench_pool(tmp, repeats)
            res["pool_long"] = bench_pool(tmp, repeats, exposures=POOL_LONG_EXPOSURES)
        if "REPRODUCE" in only:
            res["reproduce"] = bench_reproduce(tmp, max(1, repeats // 2))
    return res
