"""Time to a posterior, and the coverage of repeated recoveries, of the worked study.

The worked study of docs/inference.md is ``scenarios/studies/inference_conformity.yaml``:
observations made by ``culture-sim run`` at conformity 3 and noise 0.01, then fitted by
``culture-sim infer`` (the scenario's own settings). Each command runs as a child process
(``python -m culture_sim``); its figures are its wall seconds and the CPU seconds of its
process tree (``RUSAGE_CHILDREN``), with the load average before and after (the machine may
be shared: wall times on a busy machine mostly measure the others).

**Time to a posterior** (the default): the observations are made once, then the fit is timed
on one worker (``--workers 1``) and on the default pool (every core), alternated ``repeats``
times; per fit the runs used, the generations (from its manifest) and the 95 % intervals.
Written as JSON to ``--out`` (default ``benchmarks/infer_results.json``).

**Coverage** (``--coverage N``): the recovery repeated for N master seeds (101, 202, ...):
new observations at the truth with master seed ``s`` and their fit on one worker with master
seed ``s + 1``; per fit each parameter's 95 % credible interval, its median, whether the
interval covers the truth and its width as a share of the prior's (in the logarithm for a
loguniform prior); per parameter the count of intervals that cover the truth out of N, with
its 95 % Clopper-Pearson interval and the probability of so few or fewer when the intervals
are calibrated (a binomial at 0.95). Written as JSON to ``--out`` (default
``benchmarks/infer_coverage.json``), a Markdown table printed. One worker makes each fit
reproducible: the same seeds give the same intervals.

Run: ``python -m benchmarks.bench_infer [--repeats 1] [--out FILE] [--keep DIR]`` or
``python -m benchmarks.bench_infer --coverage 10 [--particles P] [--out FILE] [--keep DIR]``;
``--coverage 5 --start 5`` makes recoveries 6 to 10 only (a study shared between processes)
and ``--merge A.json B.json`` joins such parts into one study.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

from culture_sim.inference.abc import DATABASE

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
STUDY = ROOT / "scenarios" / "studies" / "inference_conformity.yaml"
#: The settings the observations are made at, which the fits are to recover.
TRUTH = {"transmission.conformity": 3.0, "transmission.noise": 0.01}
SETTINGS = {"one worker": ["--workers", "1"], "default pool": []}
#: The credible level of the intervals, and the nominal coverage of a calibrated one.
LEVEL = 0.95


def _sets(settings: dict) -> list[str]:
    return [a for path, v in settings.items() for a in ("--set", f"{path}={v}")]


def _command(args: list[str]) -> dict:
    """Run ``python -m culture_sim ARGS``; its wall and CPU seconds."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "culture_sim", *map(str, args)], check=True, cwd=ROOT)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return {"wall_s": round(wall, 2), "cpu_s": round(cpu, 2)}


def observe(folder: Path, seed: int | None = None) -> dict:
    """``culture-sim run`` of the study at the truth into ``folder`` (master seed ``seed``)."""
    seeded = [] if seed is None else ["--set", f"seed={seed}"]
    argv = ["run", STUDY, "--out", folder, "--quiet", "--no-plots", "--workers", "1"]
    return _command([*argv, *_sets(TRUTH), *seeded])


def fit(folder: Path, observed: Path, extra: list[str]) -> dict:
    """``culture-sim infer`` of the study on ``observed``; times, runs, generations."""
    argv = ["infer", STUDY, "--out", folder, "--quiet", "--no-plots"]
    timing = _command([*argv, "--set", f"inference.observed={observed}", *extra])
    manifest = json.loads((folder / "manifest.json").read_text())
    timing.update(
        runs=manifest["runs"]["total"],
        generations=manifest["runs"]["generations"],
        workers=manifest["engine"].get("workers"),
    )
    return timing


def quantiles(folder: Path) -> dict[str, dict[str, float]]:
    """Per parameter the last generation's weighted 2.5 %, 50 % and 97.5 % quantiles.

    The same quantiles as ``report.md``'s (pyabc's weighted quantile).
    """
    import pandas as pd
    from pyabc.weighted_statistics import weighted_quantile

    post = pd.read_csv(folder / "posterior.csv")
    last = post[post["generation"] == post["generation"].max()]
    w = last["weight"].to_numpy()
    tail = (1 - LEVEL) / 2
    out = {}
    for path in TRUTH:
        x = last[path].to_numpy()
        low, median, high = (float(weighted_quantile(x, w, alpha=a)) for a in (tail, 0.5, 1 - tail))
        out[path] = {"low": low, "median": median, "high": high}
    return out


def prior_share(prior: dict, low: float, high: float) -> float:
    """``[low, high]``'s width as a share of the prior's (in the logarithm for loguniform)."""
    f = math.log if prior["prior"] == "loguniform" else float
    return (f(high) - f(low)) / (f(prior["high"]) - f(prior["low"]))


def timings(repeats: int, tmp: Path) -> dict:
    """Make the observations once, then time each setting ``repeats`` times, alternated.

    ``tmp``: the folder the observations and the fits are written to.
    """
    result = {"load_before": os.getloadavg(), "cores": os.cpu_count(), "settings": {}}
    observed = tmp / "observed"
    observe(observed)
    for k in range(repeats):
        for name, extra in SETTINGS.items():
            out = tmp / f"fit-{k}-{name.replace(' ', '-')}"
            timing = fit(out, observed, extra)
            timing["interval_95"] = {
                path: [round(q["low"], 4), round(q["high"], 4)]
                for path, q in quantiles(out).items()
            }
            result["settings"].setdefault(name, []).append(timing)
    result["load_after"] = os.getloadavg()
    return result


def recover(tmp: Path, seed: int, extra: list[str] | None = None) -> dict:
    """One recovery: observations at the truth (master seed ``seed``) and their fit.

    The fit runs on one worker with master seed ``seed + 1``; ``extra`` are further
    ``--set`` arguments of the fit (e.g. ``["--set", "inference.particles=30"]``).
    """
    from pyabc import History

    observed, out = tmp / f"observed-{seed}", tmp / f"fit-{seed}"
    made = observe(observed, seed)
    timing = fit(out, observed, ["--workers", "1", "--set", f"seed={seed + 1}", *(extra or [])])
    priors = yaml.safe_load(STUDY.read_text())["inference"]["parameters"]
    observed_stats = History(f"sqlite:///{out / DATABASE}").observed_sum_stat()
    parameters = {}
    for path, q in quantiles(out).items():
        parameters[path] = {
            **{k: round(v, 5) for k, v in q.items()},
            "covers": bool(q["low"] <= TRUTH[path] <= q["high"]),
            "prior_share": round(prior_share(priors[path], q["low"], q["high"]), 3),
        }
    return {
        "seed": seed,
        "fit_seed": seed + 1,
        "wall_s": round(made["wall_s"] + timing["wall_s"], 2),
        "cpu_s": round(made["cpu_s"] + timing["cpu_s"], 2),
        "runs": timing["runs"],
        "generations": timing["generations"],
        "observed": {k: round(float(v), 4) for k, v in observed_stats.items()},
        "parameters": parameters,
    }


def seeds(n: int, start: int = 0) -> list[int]:
    """The master seeds of recoveries ``start + 1`` to ``start + n``: 101, 202, ... (the fits
    use ``s + 1``)."""
    return [101 * (k + 1) for k in range(start, start + n)]


def binomial_summary(covered: int, n: int) -> dict:
    """``covered`` of ``n``: the share, its 95 % Clopper-Pearson interval, and the chance of
    ``covered`` or fewer when each interval covers the truth with probability ``LEVEL``."""
    from scipy.stats import beta, binom

    low = float(beta.ppf(0.025, covered, n - covered + 1)) if covered > 0 else 0.0
    high = float(beta.ppf(0.975, covered + 1, n - covered)) if covered < n else 1.0
    return {
        "covered": covered,
        "studies": n,
        "share": round(covered / n, 3),
        "interval_95": [round(low, 3), round(high, 3)],
        "p_this_few_if_calibrated": round(float(binom.cdf(covered, n, LEVEL)), 4),
    }


def coverage(
    n: int, tmp: Path, extra: list[str] | None = None, out: Path | None = None, start: int = 0
) -> dict:
    """``n`` recoveries (:func:`recover`) and the coverage of each parameter's intervals.

    ``out``: a JSON file rewritten after each recovery (so a stopped study keeps its fits);
    ``start``: the recoveries to skip (their seeds), to share a study between processes.
    """
    result = {"load_before": os.getloadavg(), "cores": os.cpu_count(), "truth": TRUTH}
    result["settings"] = {"study": str(STUDY.relative_to(ROOT)), "fit_sets": extra or []}
    fits = []
    for seed in seeds(n, start):
        fits.append(recover(tmp, seed, extra))
        result.update(_coverage_of(fits), fits=fits, load_after=os.getloadavg())
        if out is not None:
            out.write_text(json.dumps(result, indent=2) + "\n")
    return result


def merge(files: list[Path]) -> dict:
    """One study of the recoveries in ``files`` (outputs of :func:`coverage`), by seed."""
    parts = [json.loads(Path(f).read_text()) for f in files]
    if len({json.dumps(p["settings"]) for p in parts}) > 1:
        raise SystemExit("the files are studies of other settings")
    fits = sorted((f for p in parts for f in p["fits"]), key=lambda f: f["seed"])
    loads = {"load_before": parts[0]["load_before"], "load_after": parts[-1]["load_after"]}
    head = {k: parts[0][k] for k in ("cores", "truth", "settings")}
    return {**head, **loads, **_coverage_of(fits), "fits": fits, "merged": [str(f) for f in files]}


def _coverage_of(fits: list[dict]) -> dict:
    summaries = {}
    for path in TRUTH:
        shares = [f["parameters"][path]["prior_share"] for f in fits]
        summary = binomial_summary(sum(f["parameters"][path]["covers"] for f in fits), len(fits))
        summary["median_prior_share"] = round(statistics.median(shares), 3)
        summaries[path] = summary
    return {
        "coverage": summaries,
        "cpu_s": round(sum(f["cpu_s"] for f in fits), 1),
        "wall_s": round(sum(f["wall_s"] for f in fits), 1),
    }


def _interval_text(q: dict) -> str:
    return f"[{q['low']:.3g}, {q['high']:.3g}]"


def coverage_table(result: dict) -> str:
    """Markdown: one row per recovery, then the coverage of each parameter."""
    paths = list(result["truth"])
    head = ["seed", "runs", "CPU s"]
    for path in paths:
        name = path.split(".")[-1]
        head += [f"{name} 95 %", "covers", "share of prior"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for f in result["fits"]:
        row = [str(f["seed"]), f"{f['runs']:,}", f"{f['cpu_s']:.0f}"]
        for path in paths:
            q = f["parameters"][path]
            row += [_interval_text(q), "yes" if q["covers"] else "no", f"{q['prior_share']:.2f}"]
        lines.append("| " + " | ".join(row) + " |")
    lines.append("")
    for path in paths:
        c = result["coverage"][path]
        low, high = c["interval_95"]
        lines.append(
            f"- `{path}`: {c['covered']} of {c['studies']} intervals cover {result['truth'][path]}"
            f" (coverage {c['share']:.0%}, 95 % interval {low:.0%}-{high:.0%}; "
            f"P(this few or fewer | calibrated) = {c['p_this_few_if_calibrated']:.3f}); "
            f"median width {c['median_prior_share']:.2f} of the prior's"
        )
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=1)
    parser.add_argument("--coverage", type=int, default=0, metavar="N", help="N recoveries")
    parser.add_argument("--particles", type=int, default=None, help="coverage: per generation")
    parser.add_argument("--start", type=int, default=0, help="coverage: recoveries to skip")
    parser.add_argument("--merge", nargs="+", default=None, help="coverage: JSON files to join")
    parser.add_argument("--out", default=None, help="the JSON file (default in benchmarks/)")
    parser.add_argument("--keep", default=None, help="keep the folders in this folder")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as scratch:
        tmp = Path(args.keep or scratch)
        if args.merge:
            result = merge(args.merge)
            out = Path(args.out or HERE / "infer_coverage.json")
        elif args.coverage:
            extra = (
                [] if args.particles is None else ["--set", f"inference.particles={args.particles}"]
            )
            out = Path(args.out or HERE / "infer_coverage.json")
            result = coverage(args.coverage, tmp, extra, out, args.start)
        else:
            result = timings(args.repeats, tmp)
            out = Path(args.out or HERE / "infer_results.json")
    text = json.dumps(result, indent=2)
    out.write_text(text + "\n")
    print(coverage_table(result) if args.coverage or args.merge else text)


if __name__ == "__main__":
    main()
