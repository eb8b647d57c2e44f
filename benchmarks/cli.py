"""What ``culture-sim`` costs a user: the workloads, through the command line.

Every figure is measured by running ``python -m culture_sim ...`` in a child process with the
default outputs (the results tables, manifest.json, figures/). A workload's cost per step is
its marginal cost: the time that more replicates add, divided by the steps they add; the
fixed cost of a command (a one-run command's wall time beyond ``culture-sim validate`` of the
same scenario: imports, kernels, figures) is a figure of its own. Peak memory is the whole
command's: the memory its process tree holds at once (``tree_pss_peak_mb``: the processes'
proportional set sizes summed, so that the pages a forked process shares with the driver
count once), beside the largest single process's resident set (``peak_rss_mb``, ``wait4``'s
``ru_maxrss``). Each figure is the median over its repeats with the min-max spread beside it.

- **W1-CLI** the §7.1 setting (one demonstrator, one ``[20,20,20]`` imitator, pattern (c),
  1/2 action + 1/2 state, synchronised), 100 exposures per run, loose (tau = 0.1) and
  proprioceptive, ``--workers 1``: the marginal microseconds per imitator step (20 against
  100 replicates; the reference engine 2 against 6), fast against reference, and the fixed
  cost of a one-run command beyond ``validate``.
- **W2-CLI** 10,000 arms (3, 4 and 5 joints, alternating) on a Watts-Strogatz graph (k=4,
  p=0.1, mutual observation), 5 demonstrators on pattern (c), action metric, tau = 0.1,
  3 exposures, measures and figures on, ``--workers 1``: the marginal agent-steps per second
  (what 2 more replicates add to a one-run command, divided by the time they add), the
  one-run command's fixed cost beyond ``validate`` and its peak memory.
- **W3-CLI** W2 at 100,000 arms with two embodiments (3 and 5 joints); ``--huge`` adds
  1,000,000 arms (time and peak memory; stopped, and reported as failed, once the memory of
  its processes together passes 8 GB, so that it cannot push a shared machine into swap). ``--only
  W3-CLI-1e6`` runs that one alone (one ``validate``, one run with the default outputs).
- **figures** what drawing the figures adds to a W2-CLI / W3-CLI run (``run`` against
  ``run --no-plots``, alternated), and ``culture-sim plot`` of the folder on its own.
- **reproduce** ``culture-sim reproduce`` (default settings).
- **pool** ``scenarios/sweep.yaml`` with 1 .. 20 runs on the default pool against
  ``--workers 1``; **pool_long** the same with 1,000 exposures per run: where the pool starts
  to pay.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent

W1_EXPOSURES = 100
#: Replicates of the two W1 commands whose difference gives the marginal cost.
W1_MARGINAL_RUNS, W1_REFERENCE_MARGINAL_RUNS = (20, 100), (2, 6)
W2_ARMS, W3_ARMS, HUGE_ARMS, POP_EXPOSURES = 10_000, 100_000, 1_000_000, 3
#: Replicates that the population workloads' marginal rate adds to a one-run command.
POP_MARGINAL_RUNS = 2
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


def _tree(pid: int) -> list[int]:
    """Process ``pid`` and its descendants now (those that end meanwhile are left out)."""
    found, todo = [], [pid]
    while todo:
        p = todo.pop()
        found.append(p)
        try:
            tasks = os.listdir(f"/proc/{p}/task")
        except OSError:
            continue
        for t in tasks:  # a child is listed under the thread that forked it
            try:
                with open(f"/proc/{p}/task/{t}/children") as f:
                    todo += [int(c) for c in f.read().split()]
            except OSError:
                pass
    return found


def _pss_mb(pid: int) -> float:
    """Proportional set size of process ``pid`` now (MB; 0 once it has gone).

    A page shared by ``n`` processes (a fork's copy-on-write pages, libraries) counts
    ``1/n`` in each, so that summed over processes it counts once.
    """
    try:
        with open(f"/proc/{pid}/smaps_rollup") as f:
            for line in f:
                if line.startswith("Pss:"):
                    return int(line.split()[1]) / 1024
    except OSError:
        pass
    return 0.0


def tree_pss_mb(pid: int) -> float:
    """The memory process ``pid`` and its descendants hold together now (MB, PSS summed)."""
    return sum(_pss_mb(p) for p in _tree(pid))


def _kill_tree(pid: int) -> None:
    """Stop process ``pid`` and every descendant (a figure process, a pool's workers)."""
    for p in _tree(pid):
        with contextlib.suppress(OSError):
            os.kill(p, signal.SIGKILL)


def _limit_address_space(mb: float):
    """A ``preexec_fn`` capping the child's address space at ``mb`` (allocations fail)."""
    import resource

    def limit():
        b = int(mb * 2**20)
        resource.setrlimit(resource.RLIMIT_AS, (b, b))

    return limit


#: Seconds between two looks at a command's memory, at least; more when one look takes
#: longer than 1/20 of it (reading a process's page counts takes ~3 ms per GB it holds).
MEMORY_POLL_S = 0.1


def _child(
    args: list[str], timeout: float = 7200, memory_mb: float | None = None, tree: bool = False
) -> dict:
    """Run ``python -m culture_sim ARGS`` (:func:`_watch`)."""
    return _watch(
        [sys.executable, "-m", "culture_sim", *args],
        timeout=timeout,
        memory_mb=memory_mb,
        tree=tree,
        env=dict(os.environ, PYTHONPATH=str(ROOT)),
        cwd=ROOT,
    )


def _watch(
    cmd: list[str],
    *,
    timeout: float = 7200,
    memory_mb: float | None = None,
    tree: bool = False,
    env: dict | None = None,
    cwd: Path | None = None,
) -> dict:
    """Run the command ``cmd``: wall seconds, CPU seconds, peak memory (MB), exit code.

    ``peak_rss_mb`` is the largest resident set of one of its processes (``wait4``'s
    ``ru_maxrss``: the command's own or a child's it waited for; Linux starts it at the
    resident set of the process that started the command, this one). A command may hold memory
    in several processes at once (the figure process ``run`` forks): with ``tree`` or
    ``memory_mb``, ``tree_pss_peak_mb`` is the largest memory the command's whole process
    tree held at once, its processes' PSS summed (pages shared copy-on-write counted once),
    looked at every :data:`MEMORY_POLL_S` or so (a peak shorter than that can be missed).

    ``memory_mb``: stop the command and its descendants (:class:`MemoryLimitExceeded`) once
    that tree's memory passes this, rather than let it push the shared machine into swap;
    each process's address space is also capped at three times as much, a bound the kernel
    enforces even between two looks.
    """
    w = time.perf_counter()
    p = subprocess.Popen(
        cmd,
        cwd=cwd,
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        preexec_fn=None if memory_mb is None else _limit_address_space(3 * memory_mb),
    )
    deadline = time.monotonic() + timeout
    seen, look = 0.0, time.monotonic()
    try:
        while True:
            pid, status, usage = os.wait4(p.pid, os.WNOHANG)
            if pid:
                break
            if time.monotonic() > deadline:
                raise TimeoutError(f"{_named(cmd)} took over {timeout} s")
            if (tree or memory_mb is not None) and time.monotonic() >= look:
                t = time.monotonic()
                seen = max(seen, tree_pss_mb(p.pid))
                look = time.monotonic() + max(MEMORY_POLL_S, 20 * (time.monotonic() - t))
                if memory_mb is not None and seen > memory_mb:
                    raise MemoryLimitExceeded(
                        f"{_named(cmd)}: the memory of its processes passed {memory_mb:.0f} MB "
                        f"after {time.perf_counter() - w:.1f} s; stopped"
                    )
            time.sleep(0.02)
    except BaseException:  # a limit, a timeout, Ctrl+C: none of its processes stays
        _kill_tree(p.pid)
        p.wait()
        p.stderr.close()
        raise
    wall = time.perf_counter() - w
    err = p.stderr.read().decode(errors="replace") if p.stderr else ""
    p.stderr.close()
    rc = os.waitstatus_to_exitcode(status)
    if rc and memory_mb is not None and "MemoryError" in err:
        raise MemoryLimitExceeded(
            f"{_named(cmd)}: out of its {3 * memory_mb:.0f} MB address space "
            f"after {wall:.1f} s (its processes held {seen:.0f} MB at the last look)"
        )
    if rc:
        raise RuntimeError(f"{_named(cmd)} exited {rc}: {err[-2000:]}")
    out = {
        "wall_s": wall,
        "peak_rss_mb": usage.ru_maxrss / 1024,
        "cpu_s": usage.ru_utime + usage.ru_stime,
    }
    if tree or memory_mb is not None:
        out["tree_pss_peak_mb"] = seen
    return out


def _named(cmd: list[str]) -> str:
    """How a message names the command ``cmd`` (``culture-sim ARGS`` for ours)."""
    if cmd[1:3] == ["-m", "culture_sim"]:
        return "culture-sim " + " ".join(cmd[3:])
    return " ".join(cmd)


def _startup(scenario: Path, repeats: int) -> list[float]:
    return [_child(["validate", str(scenario)])["wall_s"] for _ in range(repeats)]


def _run(
    scenario: Path, out: Path, *extra: str, memory_mb: float | None = None, tree: bool = False
) -> dict:
    if out.exists():
        shutil.rmtree(out)
    return _child(
        ["run", str(scenario), "--out", str(out), "--quiet", *extra], memory_mb=memory_mb, tree=tree
    )


def _ticks(scenario: Path) -> tuple[int, int]:
    """``(agents, ticks)`` of the scenario's first run (its model built, not run)."""
    from culture_sim.scenario import load_scenario
    from culture_sim.scenario.build import build_model
    from culture_sim.scenario.runs import expand_runs

    spec = expand_runs(load_scenario(str(scenario)))[0]
    model = build_model(spec)
    return model.n_agents, model.total_ticks


def bench_w1_cli(tmp: Path, repeats: int) -> dict:
    """W1-CLI: the marginal cost per imitator step, fast against reference, and the fixed cost.

    Every command is ``culture-sim run --workers 1`` with the default outputs. The marginal
    cost is the time that more replicates add, divided by their imitator steps: 20 against 100
    replicates on the fast engine, 2 against 6 on the reference engine (whose cost per step
    does not depend on the count). The fixed cost is a one-run command's wall time beyond
    ``culture-sim validate`` of the same scenario (imports, kernels, tables and figures).
    The commands of a repeat are alternated; each figure is the median over the repeats.
    """
    out = {}
    counts = {"fast": W1_MARGINAL_RUNS, "reference": W1_REFERENCE_MARGINAL_RUNS}
    for setting in W1_SETTINGS:
        sc = tmp / f"w1-{setting}.yaml"
        sc.write_text(w1_scenario(setting, 1))
        _, ticks = _ticks(sc)
        steps = ticks - 1  # the imitator starts one tick after the demonstrator
        wall: dict = {"validate": [], "one_run": []}
        for engine, (lo, hi) in counts.items():
            wall[(engine, lo)], wall[(engine, hi)] = [], []
        for _ in range(repeats):
            wall["validate"].append(_startup(sc, 1)[0])
            wall["one_run"].append(_run(sc, tmp / "w1", "--workers", "1")["wall_s"])
            for engine, pair in counts.items():
                for n in pair:
                    args = ["--workers", "1", "--set", f"engine={engine}"]
                    args += ["--set", f"replicates={n}"]
                    wall[(engine, n)].append(_run(sc, tmp / "w1", *args)["wall_s"])
        marginal = {
            engine: [
                (b - a) / ((hi - lo) * steps) * 1e6
                for a, b in zip(wall[(engine, lo)], wall[(engine, hi)], strict=True)
            ]
            for engine, (lo, hi) in counts.items()
        }
        out[setting] = {
            "exposures": W1_EXPOSURES,
            "imitator_steps_per_run": steps,
            "validate_s": _spread(wall["validate"]),
            "one_run_s": _spread(wall["one_run"]),
            "fixed_cost_s": _spread(
                [r - v for r, v in zip(wall["one_run"], wall["validate"], strict=True)]
            ),
            "fast_runs": list(counts["fast"]),
            "reference_runs": list(counts["reference"]),
            "fast_marginal_us_per_step": _spread(marginal["fast"]),
            "reference_marginal_us_per_step": _spread(marginal["reference"]),
            "marginal_speedup": _spread(
                [r / f for r, f in zip(marginal["reference"], marginal["fast"], strict=True)]
            ),
        }
    return out


def _population(
    tmp: Path, name: str, size: int, embodiments, repeats: int, memory_mb: float | None = None
) -> dict:
    """One population workload through ``run`` with the default outputs.

    The rate is the marginal one: the agent-steps that :data:`POP_MARGINAL_RUNS` more
    replicates add, divided by the time they add (``run_s`` of the one-run command against
    the command with more replicates, alternated, pair by pair); ``fixed_cost_s`` is the
    one-run command beyond ``validate``. ``figures_s`` is what drawing the figures adds to a
    one-run command (against ``--no-plots``); ``plot_s`` is ``culture-sim plot`` of the
    folder on its own, start-up included. Peak memory is the one-run command's. With
    ``memory_mb`` (the 10^6-arm run) one run is made, with its figures, and stopped beyond
    that memory (the figure then says so instead of a time).
    """
    sc = tmp / f"{name}.yaml"
    sc.write_text(population_scenario(size, embodiments, POP_EXPOSURES))
    start = _startup(sc, 1 if memory_mb is not None else max(2, repeats))  # (huge: minutes)
    fig = {
        "arms": size,
        "exposures": POP_EXPOSURES,
        "embodiments": embodiments,
        "startup_s": _spread(start),
    }
    runs, more, bare, plots = [], [], [], []
    folder = tmp / name
    extra = POP_MARGINAL_RUNS if memory_mb is None else 0
    try:
        for _ in range(repeats):
            if extra:
                more.append(_run(sc, folder, "--workers", "1", "--set", f"replicates={1 + extra}"))
                more[-1]["agent_steps"] = _agent_steps_of_folder(folder, size)
            runs.append(_run(sc, folder, "--workers", "1", memory_mb=memory_mb, tree=True))
            runs[-1]["agent_steps"] = _agent_steps_of_folder(folder, size)
            plots.append(_child(["plot", str(folder)], tree=True))
            if memory_mb is None:  # (a huge run is made once, with its figures)
                bare.append(_run(sc, folder, "--workers", "1", "--no-plots", tree=True))
    except MemoryLimitExceeded as e:
        fig["failed"] = str(e)
        fig["memory_limit_mb"] = memory_mb
        return fig
    fig["agent_steps_per_run"] = runs[0]["agent_steps"]
    fig["run_s"] = _spread([r["wall_s"] for r in runs])
    fig["fixed_cost_s"] = _spread([r["wall_s"] - v for r, v in zip(runs, start, strict=False)])
    fig["peak_rss_mb"] = _spread([r["peak_rss_mb"] for r in runs])
    fig["tree_pss_peak_mb"] = _spread([r["tree_pss_peak_mb"] for r in runs])
    fig["plot_s"] = _spread([p["wall_s"] for p in plots])
    fig["plot_peak_rss_mb"] = _spread([p["peak_rss_mb"] for p in plots])
    fig["plot_tree_pss_peak_mb"] = _spread([p["tree_pss_peak_mb"] for p in plots])
    if bare:
        fig["run_no_plots_s"] = _spread([r["wall_s"] for r in bare])
        fig["no_plots_peak_rss_mb"] = _spread([r["peak_rss_mb"] for r in bare])
        fig["no_plots_tree_pss_peak_mb"] = _spread([r["tree_pss_peak_mb"] for r in bare])
        fig["figures_s"] = _spread(
            [r["wall_s"] - b["wall_s"] for r, b in zip(runs, bare, strict=True)]
        )
    if more:
        fig["marginal_runs"] = extra
        fig["runs_s"] = _spread([m["wall_s"] for m in more])
        fig["agent_steps_per_s"] = _spread(
            [
                (m["agent_steps"] - r["agent_steps"]) / (m["wall_s"] - r["wall_s"])
                for m, r in zip(more, runs, strict=True)
            ]
        )
    return fig


def _agent_steps_of_folder(folder: Path, arms: int) -> int:
    """The agent-steps of a finished population folder's runs, from its ``exposures.csv``.

    Every arm steps on every tick of its run. An imitator at distance ``d`` from the nearest
    demonstrator starts ``d`` ticks late (one tick per level), so a run lasts its farthest
    distance plus its exposures' windows.
    """
    import csv

    from culture_sim.rabit.behaviour import resolve_behaviour

    far: dict[str, int] = {}
    with open(folder / "exposures.csv", newline="") as f:
        for r in csv.DictReader(f):
            far[r["run_id"]] = max(far.get(r["run_id"], 0), int(r["distance"] or 0))
    window = POP_EXPOSURES * len(resolve_behaviour("paper.c"))
    return sum(arms * (d + window) for d in far.values())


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
