"""What ``culture-sim analyse`` costs on a 10,000-run results folder (synthetic).

Two synthetic folders of 10,000 completed runs each (3 agents x 10 exposures per run, so
300,000 ``exposures.csv`` rows; the tables have the real columns, the values are drawn at
random with a dependence on the parameters), written once outside the timings:

- ``grid``: a sweep of 50 points x 200 replicates (50 summaries per measure with a bootstrap
  interval of 200 values, 49 comparisons per measure: each point against the first);
- ``lhs``: an LHS design of 10,000 points x 1 replicate over three parameters (10,000
  summaries of one value, no comparisons, rank correlations in the report).

For each, :func:`~culture_sim.analysis.analyse` (every measure, report and figures included)
is timed ``repeats`` times in this process; the figures are the median wall and CPU seconds and
the peak RSS of the process. Against a baseline measured in the same run: reading the folder's
two tables with pandas (``read_s``), the floor of any analysis. The load average before and
after is reported: the machine is shared.

Run: ``python -m benchmarks.bench_analyse`` (prints JSON).
"""

from __future__ import annotations

import json
import os
import resource
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

RUNS = 10_000
AGENTS = ("model0", "imitator0", "imitator1")
EXPOSURES = 10


def _scenario(kind: str) -> dict:
    base = {
        "name": f"bench-analyse-{kind}",
        "seed": 1,
        "exposures": EXPOSURES,
        "agents": [
            {"id": "model0", "lengths": [20, 20, 20], "behaviour": "paper.c"},
            {"id": "imitator0", "lengths": [20, 20, 20]},
            {"id": "imitator1", "lengths": [30, 30]},
        ],
        "output": {"figures": False},
    }
    if kind == "grid":
        base["replicates"] = 200
        base["sweep"] = {
            "alice.looseness": [round(0.02 * k, 2) for k in range(10)],
            "alice.proposals": [1, 2, 3, 4, 5],
        }
    else:
        base["replicates"] = 1
        base["design"] = {
            "kind": "lhs",
            "samples": RUNS,
            "parameters": {
                "alice.looseness": {"low": 0.0, "high": 0.4},
                "alice.proposals": {"low": 1, "high": 4},
                "alice.proprioception": {"values": [False, True]},
            },
        }
    return base


def make_folder(out: Path, kind: str) -> None:
    """Write a synthetic results folder of :data:`RUNS` completed runs."""
    import pandas as pd

    from culture_sim.batch.folder import write_points
    from culture_sim.batch.layout import RUN_COLUMNS
    from culture_sim.batch.manifest import write_manifest
    from culture_sim.model.model import EXPOSURE_COLUMNS
    from culture_sim.scenario.design import point_labels
    from culture_sim.scenario.runs import scenario_points
    from culture_sim.scenario.validate import validate_data

    sc = validate_data(_scenario(kind))
    points = scenario_points(sc)
    reps = sc.replicates
    paths = list(points[0])
    out.mkdir(parents=True)
    labels = point_labels(points)
    write_points(out, paths, [(k, labels[k], p) for k, p in enumerate(points)])
    rng = np.random.default_rng(0)
    n = len(points) * reps
    pid = np.repeat(np.arange(len(points)), reps)
    loose = np.array([points[k]["alice.looseness"] for k in pid])
    runs = pd.DataFrame(
        {
            "run_id": np.arange(n),
            "replicate": np.tile(np.arange(reps), len(points)),
            "seed": rng.integers(0, 2**62, n),
            "point_id": pid,
        }
    )
    for p in paths:
        runs[p] = [points[k][p] for k in pid]
    runs["status"] = "ok"
    runs["message"] = ""
    runs["wall_s"] = 0.01
    runs["n_agents"] = 3
    runs["n_edges"] = 2
    runs["converged_tick"] = np.where(rng.random(n) < 0.3, np.nan, rng.integers(72, 720, n))
    runs["traditions"] = rng.integers(1, 3, n)
    share = rng.uniform(0.5, 1.0, n)
    runs["diversity_shannon"] = -share * np.log(share)
    runs["diversity_simpson"] = 1 - share**2
    runs["consensus"] = share
    for c in RUN_COLUMNS:  # measures not drawn here: empty
        if c not in runs:
            runs[c] = np.nan
    runs = runs[["run_id", "replicate", "seed", "point_id", *paths, *RUN_COLUMNS]]
    runs.to_csv(out / "runs.csv", index=False)
    rows = n * len(AGENTS) * EXPOSURES
    run_id = np.repeat(np.arange(n), len(AGENTS) * EXPOSURES)
    ex = pd.DataFrame(
        {
            "run_id": run_id,
            "replicate": runs["replicate"].to_numpy()[run_id],
            "seed": runs["seed"].to_numpy()[run_id],
            "point_id": pid[run_id],
        }
    )
    for p in paths:
        ex[p] = runs[p].to_numpy()[run_id]
    agent = np.tile(np.repeat(np.arange(len(AGENTS)), EXPOSURES), n)
    exposure = np.tile(np.arange(EXPOSURES), n * len(AGENTS))
    cols = {c: np.full(rows, np.nan) for c in EXPOSURE_COLUMNS}
    cols["agent"] = np.array(AGENTS)[agent]
    cols["generation"] = np.where(agent == 0, 0, 1)
    cols["model"] = np.where(agent == 0, "", "model0")
    cols["role"] = np.where(agent == 0, "demonstrator", "imitator")
    cols["n_joints"] = np.where(agent == 2, 2, 3)
    cols["lengths"] = np.where(agent == 2, "30|30", "20|20|20")
    cols["exposure"] = exposure
    err = rng.gamma(2.0, 1.0, rows) * (1 + 5 * loose[run_id]) / (1 + exposure)
    cols["error"] = np.where(agent == 0, np.nan, err)
    cols["library_keys"] = np.where(agent == 0, np.nan, rng.integers(1, 300, rows))
    cols["shape_disparity_to_origin"] = np.where(agent == 0, np.nan, rng.uniform(0, 1, rows))
    for c in EXPOSURE_COLUMNS:
        ex[c] = cols[c]
    ex.to_csv(out / "exposures.csv", index=False)
    write_manifest(
        out,
        scenario={"name": sc.name, "content": sc.model_dump(mode="json")},
        executor={"kind": "synthetic"},
        runs={"total": n, "ok": n, "failed": 0},
        started="synthetic",
    )


def _time(fn) -> tuple[float, float]:
    t0, c0 = time.perf_counter(), time.process_time()
    fn()
    return time.perf_counter() - t0, time.process_time() - c0


def main(repeats: int = 3) -> dict:
    """Time ``analyse`` on both folders; return the figures."""
    import pandas as pd

    from culture_sim.analysis import analyse

    load_before = os.getloadavg()
    result: dict = {"runs": RUNS, "repeats": repeats, "load_before": load_before}
    with tempfile.TemporaryDirectory() as tmp:
        for kind in ("grid", "lhs"):
            folder = Path(tmp) / kind
            make_folder(folder, kind)
            read, wall, cpu = [], [], []
            for _ in range(repeats):
                read.append(
                    _time(
                        lambda f=folder: (
                            pd.read_csv(f / "runs.csv"),
                            pd.read_csv(f / "exposures.csv"),
                        )
                    )[0]
                )
                w, c = _time(lambda f=folder: analyse(f))
                wall.append(w)
                cpu.append(c)
            result[kind] = {
                "points": int(pd.read_csv(folder / "points.csv").shape[0]),
                "exposure_rows": RUNS * len(AGENTS) * EXPOSURES,
                "read_s": statistics.median(read),
                "analyse_s": statistics.median(wall),
                "analyse_cpu_s": statistics.median(cpu),
                "ratio_to_read": statistics.median(wall) / statistics.median(read),
            }
    result["peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    result["load_after"] = os.getloadavg()
    return result


if __name__ == "__main__":
    print(json.dumps(main(), indent=2))
