"""What ``culture-sim nbda`` costs a user on 1,000 individuals, through the command line.

The data are drawn from the NBDA model itself (:func:`culture_sim.inference.nbda.simulate`:
``s = 3``, ``lambda0 = 0.01``, 5 individuals knowledgeable from the start) on a 1,000-node
Watts-Strogatz network (k = 6, p = 0.1, undirected: mutual observation, written as an edge
list of both directions), observed until time 60. Two data sets:

- ``discrete``: acquisitions recorded at the whole times 1 .. 60 (many ties);
- ``continuous``: exact times (one acquisition per recorded time, so TADA and OADA cut the
  observation at every acquisition: the largest number of intervals for this size).

Each is fitted ``repeats`` times with ``python -m culture_sim nbda --acquisitions CSV
--network EDGES`` in a child process (the wall time of the whole command: start-up, reading,
both fits with their profile intervals, writing), beside ``python -m culture_sim --version``
(start-up alone), and alternated with the same command with ``--no-plots`` (no
``nbda_profile.png``: the fit alone). Medians of the wall time with the min-max spread, and
the median CPU time (user + system) of the command, which a busy machine disturbs less.
Results go to ``benchmarks/nbda_results.json``. Run with
``python -m benchmarks.bench_nbda [repeats]``.
"""

from __future__ import annotations

import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
N_INDIVIDUALS, S_TRUE, LAMBDA0_TRUE, END = 1_000, 3.0, 0.01, 60


def _data(folder: Path, continuous: bool) -> tuple[Path, Path, int]:
    """Write a simulated data set; ``(acquisitions CSV, edge list, acquisitions)``."""
    import math

    import networkx as nx
    import numpy as np

    from culture_sim.inference.nbda import simulate

    g = nx.watts_strogatz_graph(N_INDIVIDUALS, 6, 0.1, seed=1)
    w = nx.to_scipy_sparse_array(g, format="csr")
    d = simulate(
        w, S_TRUE, LAMBDA0_TRUE, demonstrators=range(5), end=END, rng=2, continuous=continuous
    )
    edges = folder / "edges.txt"
    edges.write_text("".join(f"{u} {v}\n{v} {u}\n" for u, v in g.edges))
    acq = folder / "acquisitions.csv"
    rows = ["individual,time"]
    rows += [
        f"{name},{'' if math.isinf(t) else repr(float(t))}"
        for name, t in zip(d.individuals, d.times, strict=True)
    ]
    acq.write_text("\n".join(rows) + "\n")
    return acq, edges, int(np.sum(np.isfinite(d.times) & (d.times > 0)))


def _timed(argv: list[str]) -> tuple[float, float]:
    """``(wall, CPU)`` seconds of one command (CPU: user + system of the child)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t = time.perf_counter()
    subprocess.run(
        [sys.executable, "-m", "culture_sim", *argv], check=True, stdout=subprocess.DEVNULL
    )
    wall = time.perf_counter() - t
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def _summary(runs: list[tuple[float, float]]) -> dict:
    walls, cpus = [w for w, _ in runs], [c for _, c in runs]
    return {
        "median_s": statistics.median(walls),
        "min_s": min(walls),
        "max_s": max(walls),
        "median_cpu_s": statistics.median(cpus),
    }


def run(repeats: int = 5) -> dict:
    """Time the command on both data sets; medians and spreads."""
    out = {
        "n_individuals": N_INDIVIDUALS,
        "repeats": repeats,
        "s_true": S_TRUE,
        "lambda0_true": LAMBDA0_TRUE,
        "end": END,
    }
    out["startup"] = _summary([_timed(["--version"]) for _ in range(repeats)])
    with tempfile.TemporaryDirectory() as tmp:
        for kind in ("discrete", "continuous"):
            folder = Path(tmp) / kind
            folder.mkdir()
            acq, edges, acquired = _data(folder, kind == "continuous")
            argv = ["nbda", "--acquisitions", str(acq), "--network", str(edges)]
            runs, bare = [], []
            for _ in range(repeats):  # alternated: with the figure (the default), without
                runs.append(_timed(argv))
                bare.append(_timed([*argv, "--no-plots"]))
            with open(folder / "nbda.csv") as fh:
                fitted = fh.read()
            out[kind] = {
                "acquired": acquired,
                **_summary(runs),
                "no_plots": _summary(bare),
                "nbda_csv": fitted,
            }
    out["load_average"] = os.getloadavg()
    return out


if __name__ == "__main__":
    result = run(int(sys.argv[1]) if len(sys.argv) > 1 else 5)
    (HERE / "nbda_results.json").write_text(json.dumps(result, indent=2) + "\n")
    print(json.dumps(result, indent=2))
