"""The benchmark suite: ``python -m benchmarks`` (or ``python benchmarks/run.py``).

Workloads (figures are medians over ``--repeats`` runs, at least 5 by default):

- **W1** §7.1 setting (one ``[20,20,20]`` imitator, pattern (c), 1/2 action + 1/2 state, sync,
  10 exposures): microseconds per imitator step with the loose (tau = 0.1), exact and
  proprioceptive settings, for the fast engine and for the plain-Python reference
  (:class:`culture_sim.engine.reference.ReferenceEngine`, the readable reading of one ALICE step),
  alternated in the same process; the ratio is reference / fast.
- **W2** 10,000 agents (3, 4 and 5 joints), Watts-Strogatz k=4 p=0.1 with mutual observation,
  5 demonstrators on pattern (c), action metric, tau = 0.1, concurrent protocol, 10 exposures:
  agent-steps per second of ``CultureModel.run()`` and the process's peak memory. Each repeat
  runs in a fresh child process (compiled kernels are loaded from numba's cache before the
  timings; the build of the population is timed apart). ``measures=False``: the fidelity
  columns are the measures module's cost (see ``w2_measures_1000``).
- **W3** W2's cost per agent-step at 100, 1,000, 10,000 and 100,000 agents (3 exposures).
- **W4** wall time of ``culture-sim --help`` and ``culture-sim validate`` on a paper scenario.
- **W1-CLI, W2-CLI, W3-CLI, POOL, REPRODUCE**: what the command line costs a user, start-up
  excluded (:mod:`benchmarks.cli`); figures are timed with W2/W3-CLI (the run against the
  same run without figures).
- **ALICE-OPTIONS** (not in the default list): the cost of ``alice.granularity`` (per model
  action, against granularity 1, on both engines), correspondences and the history mechanism
  (:mod:`benchmarks.bench_alice_options`), under ``alice_options``.
- Every ``benchmarks/bench_*.py`` exposing ``run() -> dict`` is run too and its figures
  included under ``extra``.

Times are wall-clock (``perf_counter``) and CPU (``process_time``); on a shared machine the CPU
figures are the steadier ones. ``results.json`` records both, the machine, the versions and
the load average before and after.

Options: ``--repeats N``, ``--quick`` (fewer repeats and smaller W3), ``--only W1,W2,...``,
``--no-extra``, ``--huge`` (W3-CLI at 10^6 arms too; ``--only W3-CLI-1e6``: that run
alone), ``--out PATH``. Workloads not run keep their figures from an existing ``--out``
file; each workload records the load average and the time it was measured at.
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import platform
import resource
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

W1_EXPOSURES = 10
W2_AGENTS, W2_EXPOSURES = 10_000, 10
W3_SIZES, W3_EXPOSURES = (100, 1_000, 10_000, 100_000), 3
W4_SCENARIO = "scenarios/paper/s7_1_loose_matching.yaml"


def _median(xs):
    return float(statistics.median(xs))


# --- W1 ----------------------------------------------------------------------------------
def _w1_once(setting: str, engine: str, seed: int) -> dict:
    from benchmarks.workloads import w1_specs
    from culture_sim.model.model import CultureModel

    specs, g = w1_specs(setting)
    m = CultureModel(specs, g, exposures=W1_EXPOSURES, engine=engine, rng=seed, measures=False)
    spent = {"wall": 0.0, "cpu": 0.0}
    run = m.engine.run

    def timed(*args, **kwargs):  # the engine's own arguments (window bounds among them)
        w, c = time.perf_counter(), time.process_time()
        out = run(*args, **kwargs)
        spent["wall"] += time.perf_counter() - w
        spent["cpu"] += time.process_time() - c
        return out

    m.engine.run = timed
    w, c = time.perf_counter(), time.process_time()
    m.run()
    wall, cpu = time.perf_counter() - w, time.process_time() - c
    steps = m.total_ticks - 1  # the imitator starts one tick after the demonstrator
    return {
        "run_us": wall / steps * 1e6,
        "run_cpu_us": cpu / steps * 1e6,
        "engine_us": spent["wall"] / steps * 1e6,
        "engine_cpu_us": spent["cpu"] / steps * 1e6,
    }


def bench_w1(repeats: int) -> dict:
    """Microseconds per imitator step, fast vs reference, alternated in this process."""
    out = {}
    for setting in ("loose", "exact", "proprioceptive"):
        _w1_once(setting, "fast", 0)  # load the compiled kernels
        per = {"fast": [], "reference": []}
        for r in range(repeats):
            for engine in ("reference", "fast"):
                per[engine].append(_w1_once(setting, engine, r))
        fig = {}
        for engine, runs in per.items():
            for k in runs[0]:
                fig[f"{engine}_{k}"] = _median([x[k] for x in runs])
        # ratios of medians, and the median of the per-repeat ratios (same-moment pairs)
        for k in ("engine_cpu_us", "run_cpu_us", "engine_us", "run_us"):
            fig[f"speedup_{k}"] = fig[f"reference_{k}"] / fig[f"fast_{k}"]
        fig["speedup_paired_run_cpu"] = _median(
            [
                a["run_cpu_us"] / b["run_cpu_us"]
                for a, b in zip(per["reference"], per["fast"], strict=True)
            ]
        )
        out[setting] = fig
    return out


# --- W2 / W3: one population run per child process ---------------------------------------
def _population_child(n_agents: int, exposures: int, measures: bool, engine: str) -> dict:
    from benchmarks.workloads import w1_specs, w2_specs
    from culture_sim.model.model import CultureModel

    # load the compiled kernels from numba's cache (~0.3 s per process) outside the timings
    CultureModel(*w1_specs("loose"), exposures=1, engine=engine, measures=False).run()
    w = time.perf_counter()
    specs, g = w2_specs(n_agents)
    m = CultureModel(specs, g, exposures=exposures, engine=engine, rng=1, measures=measures)
    build = time.perf_counter() - w
    w, c = time.perf_counter(), time.process_time()
    result = m.run()
    wall, cpu = time.perf_counter() - w, time.process_time() - c
    steps = n_agents * m.total_ticks
    keys, acts = m.engine.library_counts(range(n_agents))
    return {
        "n_agents": n_agents,
        "exposures": exposures,
        "ticks": m.total_ticks,
        "agent_steps": steps,
        "build_s": build,
        "run_s": wall,
        "run_cpu_s": cpu,
        "agent_steps_per_s": steps / wall,
        "agent_steps_per_cpu_s": steps / cpu,
        "us_per_agent_step": wall / steps * 1e6,
        "cpu_us_per_agent_step": cpu / steps * 1e6,
        "rows": len(result.exposures),
        "mean_library_keys": float(keys.mean()),
        "mean_library_actions": float(acts.mean()),
        "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
    }


def _population(
    n_agents: int,
    exposures: int,
    measures: bool = False,
    engine: str = "fast",
    timeout: float = 3600,
) -> dict:
    cmd = [
        sys.executable,
        str(HERE / "run.py"),
        "--child",
        json.dumps([n_agents, exposures, measures, engine]),
    ]
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, cwd=ROOT)
    if p.returncode:
        raise RuntimeError(f"child failed: {p.stderr[-2000:]}")
    return json.loads(p.stdout.strip().splitlines()[-1])


def _summarise(runs: list[dict]) -> dict:
    keys = [k for k, v in runs[0].items() if isinstance(v, float)]
    out = {k: _median([r[k] for r in runs]) for k in keys}
    out.update({k: v for k, v in runs[0].items() if not isinstance(v, float)})
    out["peak_rss_mb_max"] = max(r["peak_rss_mb"] for r in runs)
    out["repeats"] = len(runs)
    return out


def bench_w2(repeats: int) -> dict:
    """W2, plus the same model with the fidelity measures on, and the reference on 200 agents."""
    _population(200, 1)  # compile / load the cache
    fig = _summarise([_population(W2_AGENTS, W2_EXPOSURES) for _ in range(repeats)])
    out = {"w2": fig}
    # what the per-window fidelity measures cost on top (measures.py), at 1,000 agents
    with_m = _summarise([_population(1_000, W2_EXPOSURES, measures=True) for _ in range(3)])
    without = _summarise([_population(1_000, W2_EXPOSURES) for _ in range(3)])
    out["w2_measures_1000"] = {
        "with_measures_cpu_us_per_agent_step": with_m["cpu_us_per_agent_step"],
        "without_measures_cpu_us_per_agent_step": without["cpu_us_per_agent_step"],
        "measures_cpu_us_per_row": (with_m["run_cpu_s"] - without["run_cpu_s"])
        / with_m["rows"]
        * 1e6,
        "repeats": 3,
    }
    # the population workload on both engines at a size the reference can do
    ref = [_population(200, 2, engine="reference") for _ in range(repeats)]
    fast = [_population(200, 2) for _ in range(repeats)]
    out["w2_200_agents_engines"] = {
        "reference_cpu_us_per_agent_step": _median([r["cpu_us_per_agent_step"] for r in ref]),
        "fast_cpu_us_per_agent_step": _median([r["cpu_us_per_agent_step"] for r in fast]),
        "repeats": repeats,
    }
    e = out["w2_200_agents_engines"]
    e["speedup_cpu"] = e["reference_cpu_us_per_agent_step"] / e["fast_cpu_us_per_agent_step"]
    return out


def bench_w3(repeats: int, sizes=W3_SIZES) -> dict:
    """Cost per agent-step against population size."""
    out = {}
    for n in sizes:
        reps = repeats if n < 100_000 else max(3, repeats // 2 + 1)
        out[str(n)] = _summarise([_population(n, W3_EXPOSURES) for _ in range(reps)])
    base = out.get("1000")
    if base and "100000" in out:
        out["ratio_100000_to_1000_cpu"] = (
            out["100000"]["cpu_us_per_agent_step"] / base["cpu_us_per_agent_step"]
        )
        out["ratio_100000_to_1000_wall"] = (
            out["100000"]["us_per_agent_step"] / base["us_per_agent_step"]
        )
    return out


# --- W4 ----------------------------------------------------------------------------------
def bench_w4(repeats: int) -> dict:
    """Start-up wall time of the command line."""
    exe = shutil.which("culture-sim") or str(Path(sys.executable).with_name("culture-sim"))
    if not Path(exe).exists():
        return {"available": False, "reason": "no culture-sim executable"}
    out = {"available": True, "executable": exe}
    for name, args in (("help", ["--help"]), ("validate", ["validate", W4_SCENARIO])):
        times, rc, err = [], 0, ""
        for _ in range(repeats):
            w = time.perf_counter()
            p = subprocess.run([exe, *args], capture_output=True, text=True, cwd=ROOT)
            times.append(time.perf_counter() - w)
            rc, err = p.returncode, p.stderr[-500:]
        out[name] = {
            "median_s": _median(times),
            "min_s": min(times),
            "returncode": rc,
            "args": args,
        }
        if rc:
            out[name]["stderr"] = err
    # the floor: starting the interpreter at all
    times = []
    for _ in range(repeats):
        w = time.perf_counter()
        subprocess.run([sys.executable, "-c", "pass"], cwd=ROOT)
        times.append(time.perf_counter() - w)
    out["python_startup_median_s"] = _median(times)
    return out


# --- other benchmark modules -------------------------------------------------------------
def bench_extra() -> dict:
    """Run every ``benchmarks/bench_*.py`` that exposes ``run() -> dict``."""
    out = {}
    for path in sorted(HERE.glob("bench_*.py")):
        name = f"benchmarks.{path.stem}"
        try:
            mod = importlib.import_module(name)
            if not callable(getattr(mod, "run", None)):
                continue
            w = time.perf_counter()
            out[path.stem] = mod.run()
            out[path.stem]["_seconds"] = time.perf_counter() - w
        except Exception as exc:  # one broken module must not lose the others' figures
            out[path.stem] = {"error": f"{type(exc).__name__}: {exc}"}
    return out


# --- report ------------------------------------------------------------------------------
def machine() -> dict:
    """Machine, versions and load."""
    import mesa
    import networkx
    import numba
    import numpy

    cpu = ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    try:
        commit = subprocess.run(
            ["git", "rev-parse", "HEAD"], capture_output=True, text=True, cwd=ROOT
        ).stdout.strip()
    except OSError:
        commit = ""
    return {
        "platform": platform.platform(),
        "cpu": cpu,
        "cpus": os.cpu_count(),
        "python": platform.python_version(),
        "numpy": numpy.__version__,
        "numba": numba.__version__,
        "mesa": mesa.__version__,
        "networkx": networkx.__version__,
        "git_commit": commit,
        "time": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
    }


def table(res: dict) -> str:
    """The figures against the targets, as text."""
    lines = [f"{'workload':<44} {'figure':>14} {'target':>12}  met", "-" * 78]

    def row(name, value, unit, target, ok):
        mark = "" if ok is None else ("yes" if ok else "NO")
        lines.append(f"{name:<44} {value:>10.3g} {unit:<4}{target:>11}  {mark}")

    w1 = res.get("W1")
    if w1:
        for s, f in w1.items():
            if s.startswith("_"):  # "_measured": when and under what load
                continue
            row(
                f"W1 {s}: fast engine, us/imitator step (cpu)",
                f["fast_engine_cpu_us"],
                "us",
                "",
                None,
            )
            row(
                f"W1 {s}: reference, us/imitator step (cpu)",
                f["reference_engine_cpu_us"],
                "us",
                "",
                None,
            )
            target = s in ("loose", "proprioceptive")
            row(
                f"W1 {s}: speed-up, engine (cpu)",
                f["speedup_engine_cpu_us"],
                "x",
                ">= 50x" if target else "",
                f["speedup_engine_cpu_us"] >= 50 if target else None,
            )
            row(f"W1 {s}: speed-up, whole run (cpu)", f["speedup_run_cpu_us"], "x", "", None)
    w2 = res.get("W2")
    if w2:
        f = w2["w2"]
        row(
            "W2 agent-steps/s (cpu time)",
            f["agent_steps_per_cpu_s"],
            "/s",
            ">= 5e5",
            f["agent_steps_per_cpu_s"] >= 5e5,
        )
        row(
            "W2 agent-steps/s (wall clock)",
            f["agent_steps_per_s"],
            "/s",
            ">= 5e5",
            f["agent_steps_per_s"] >= 5e5,
        )
        row(
            "W2 peak memory (max over repeats)",
            f["peak_rss_mb_max"],
            "MB",
            "< 1024",
            f["peak_rss_mb_max"] < 1024,
        )
        m = w2["w2_measures_1000"]
        row(
            "W2@1000 with fidelity measures, cpu us/step",
            m["with_measures_cpu_us_per_agent_step"],
            "us",
            "",
            None,
        )
        row(
            "W2@1000 without measures, cpu us/step",
            m["without_measures_cpu_us_per_agent_step"],
            "us",
            "",
            None,
        )
        e = w2["w2_200_agents_engines"]
        row("W2@200 speed-up fast/reference (cpu)", e["speedup_cpu"], "x", "", None)
    w3 = res.get("W3")
    if w3:
        for n in (k for k in w3 if k.isdigit()):
            row(
                f"W3 {int(n):>7,} agents: cpu us/agent-step",
                w3[n]["cpu_us_per_agent_step"],
                "us",
                "",
                None,
            )
        if "ratio_100000_to_1000_cpu" in w3:
            r = w3["ratio_100000_to_1000_cpu"]
            row("W3 cost 100,000 / 1,000 (cpu)", r, "x", "<= 2x", r <= 2)
            row(
                "W3 cost 100,000 / 1,000 (wall)",
                w3["ratio_100000_to_1000_wall"],
                "x",
                "<= 2x",
                w3["ratio_100000_to_1000_wall"] <= 2,
            )
    w4 = res.get("W4")
    if w4:
        if not w4.get("available"):
            lines.append("W4 culture-sim: not available")
        else:
            row(
                "W4 culture-sim --help (wall)",
                w4["help"]["median_s"],
                "s",
                "< 0.5 s",
                w4["help"]["median_s"] < 0.5,
            )
            row("W4 culture-sim validate (wall)", w4["validate"]["median_s"], "s", "", None)
            row("W4 python -c pass (wall)", w4["python_startup_median_s"], "s", "", None)
    for s, f in res.get("W1-CLI", {}).items():
        if s.startswith("_") or "marginal_speedup" not in f:
            continue
        row(
            f"W1-CLI {s}: fast, marginal us/imitator step",
            f["fast_marginal_us_per_step"]["median"],
            "us",
            "",
            None,
        )
        row(
            f"W1-CLI {s}: reference, marginal us/imitator step",
            f["reference_marginal_us_per_step"]["median"],
            "us",
            "",
            None,
        )
        sp = f["marginal_speedup"]["median"]
        row(f"W1-CLI {s}: marginal speed-up", sp, "x", ">= 50x", sp >= 50)
        fixed = f["fixed_cost_s"]["median"]
        row(f"W1-CLI {s}: one-run command beyond validate", fixed, "s", "<= 2 s", fixed <= 2)
    for name, steps_target, mem_target in (("W2-CLI", 5e5, 1024), ("W3-CLI", 4e5, 2048)):
        f = res.get(name)
        if not f:
            continue
        if "agent_steps_per_s" in f:
            v = f["agent_steps_per_s"]["median"]
            target = f">= {steps_target:.0e}"
            row(f"{name} marginal agent-steps/s", v, "/s", target, v >= steps_target)
        if "fixed_cost_s" in f:
            fixed = f["fixed_cost_s"]["median"]
            row(f"{name} one-run command beyond validate", fixed, "s", "", None)
        v = f["tree_pss_peak_mb"]["max"]
        row(f"{name} peak memory, all processes", v, "MB", f"< {mem_target}", v < mem_target)
        row(f"{name} peak memory, largest process", f["peak_rss_mb"]["max"], "MB", "", None)
        if "figures_s" in f:  # what the figures add to the run (run against --no-plots)
            v = f["figures_s"]["median"]
            ok = v <= 5 if name == "W3-CLI" else None
            row(f"{name} figures in the run", v, "s", "<= 5 s" if ok is not None else "", ok)
    f = res.get("W3-CLI-1e6")
    if f and "failed" in f:
        row(f"W3-CLI 10^6 arms: {f['failed']}", f["memory_limit_mb"], "MB", "< 8192", False)
    elif f:
        row("W3-CLI 10^6 arms: run", f["run_s"]["median"], "s", "", None)
        v = f["tree_pss_peak_mb"]["max"]
        row("W3-CLI 10^6 arms: peak memory, all processes", v, "MB", "< 8192", v < 8192)
        row("W3-CLI 10^6 arms: largest process", f["peak_rss_mb"]["max"], "MB", "", None)
    f = res.get("reproduce")
    if f:
        v = f["wall_s"]["median"]
        row("culture-sim reproduce", v, "s", "<= 10 s", v <= 10)
    for series in ("pool", "pool_long"):
        for n, f in res.get(series, {}).items():
            if n.startswith("_"):
                continue
            v = f["default_over_workers_1"]
            row(f"{series}: {n} runs, default / --workers 1", v, "x", "<= 1", v <= 1)
    for name, f in res.get("extra", {}).items():
        nums = {
            k: v for k, v in f.items() if isinstance(v, (int, float)) and not isinstance(v, bool)
        }
        # the headline figures first (efficiencies, overheads), then the others
        order = sorted(
            nums,
            key=lambda k: (
                not any(w in k for w in ("efficiency", "overhead", "speedup", "ratio")),
                k,
            ),
        )
        for k, v in [(k, nums[k]) for k in order][:10]:
            row(f"{name}: {k}"[:44], float(v), "", "", None)
        if "error" in f:
            lines.append(f"{name}: {f['error']}")
    return "\n".join(lines)


def main(argv=None) -> int:
    """Run the suite, print the table, write results.json."""
    ap = argparse.ArgumentParser(prog="python -m benchmarks", description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--quick", action="store_true", help="3 repeats, W3 up to 10,000 agents")
    ap.add_argument(
        "--only",
        default="W1,W2,W3,W4,W1-CLI,W2-CLI,W3-CLI,POOL,REPRODUCE",
        help="comma-separated workloads",
    )
    ap.add_argument("--huge", action="store_true", help="W3-CLI at 1,000,000 arms too")
    ap.add_argument("--no-extra", action="store_true", help="skip benchmarks/bench_*.py")
    ap.add_argument("--out", default=str(HERE / "results.json"))
    ap.add_argument("--child", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        print(json.dumps(_population_child(*json.loads(args.child))))
        return 0
    repeats = 3 if args.quick else max(args.repeats, 1)
    only = {w.strip().upper() for w in args.only.split(",")}
    res: dict = {"machine": machine(), "repeats": repeats, "load_before": os.getloadavg()}
    t0 = time.perf_counter()

    def measure(name, fn, *a):
        load = os.getloadavg()
        res[name] = fn(*a)
        if isinstance(res[name], dict):
            res[name]["_measured"] = {
                "time": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
                "load_before": load,
                "load_after": os.getloadavg(),
                "repeats": repeats,
            }

    if "W1" in only:
        measure("W1", bench_w1, repeats)
    if "W2" in only:
        measure("W2", bench_w2, repeats)
    if "W3" in only:
        measure("W3", bench_w3, repeats, W3_SIZES[:3] if args.quick else W3_SIZES)
    if "W4" in only:
        measure("W4", bench_w4, max(repeats, 5))
    if "ALICE-OPTIONS" in only:  # also among the extras; on its own with --no-extra
        from benchmarks import bench_alice_options

        measure("alice_options", bench_alice_options.run, repeats)
    cli_only = only & {"W1-CLI", "W2-CLI", "W3-CLI", "W3-CLI-1E6", "POOL", "REPRODUCE"}
    if cli_only:
        from benchmarks import cli

        load = os.getloadavg()
        for name, fig in cli.run_all(cli_only, repeats, args.huge).items():
            fig["_measured"] = {
                "time": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
                "load_before": load,
                "load_after": os.getloadavg(),
                "repeats": repeats,
            }
            res[name] = fig
    if not args.no_extra:
        measure("extra", bench_extra)
    res["load_after"] = os.getloadavg()
    res["seconds"] = time.perf_counter() - t0
    print(table(res))
    print(
        f"\nload average before {res['load_before']}, after {res['load_after']}; "
        f"{res['seconds']:.0f} s"
    )
    # keep the figures of the workloads not run this time
    old = json.loads(Path(args.out).read_text()) if Path(args.out).exists() else {}
    Path(args.out).write_text(json.dumps({**old, **res}, indent=2) + "\n")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
