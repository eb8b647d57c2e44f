"""What the diffusion measures add to a 10,000-arm run.

The W2 workload (10,000 arms, Watts-Strogatz, 5 demonstrators on pattern (c), 10 exposures,
``measures=False`` so that the per-exposure fidelity path, timed elsewhere, does not hide the
cost) runs with the new measures and, alternated in the same process, with them replaced by
stubs (the *baseline*). Two figures:

- ``share_in_run``: the time spent inside the tradition labelling
  (:meth:`~culture_sim.measures.traditions.TraditionLabeller.label_codes`) and the end-of-run
  diffusion measures and tables (``CultureModel._diffusion``), over the rest of the same run;
- ``ratio_to_baseline``: median wall time with the measures over median wall time without.

The target is at most 1.10. Run alone with ``python -m benchmarks.bench_diffusion [repeats]``.
"""

from __future__ import annotations

import os
import statistics
import sys
import time

N_AGENTS, EXPOSURES = 10_000, 10


def _once(stub: bool, seed: int) -> dict:
    from benchmarks.workloads import w2_specs
    from culture_sim.model.model import CultureModel

    specs, g = w2_specs(N_AGENTS, 5, seed)
    m = CultureModel(specs, g, exposures=EXPOSURES, rng=seed, measures=False)
    spent = [0.0]
    label, diffusion = m.labeller.label_codes, m.results.diffusion

    def timed(fn):
        def inner(*a, **k):
            t = time.perf_counter()
            try:
                return fn(*a, **k)
            finally:
                spent[0] += time.perf_counter() - t

        return inner

    if stub:
        import numpy as np

        m.labeller.label_codes = lambda beh, nj, lg, codes=None: (
            np.zeros(len(beh), np.int64),
            np.zeros(len(beh), bool),
        )
        m.results.diffusion = lambda summary: {}
    else:
        m.labeller.label_codes, m.results.diffusion = timed(label), timed(diffusion)
    t = time.perf_counter()
    m.run()
    return {"wall": time.perf_counter() - t, "measures": spent[0]}


def run(repeats: int = 3) -> dict:
    """Alternate ``repeats`` runs with and without the new measures; medians and ratios."""
    full, base = [], []
    for r in range(repeats):
        full.append(_once(False, r))
        base.append(_once(True, r))
    wall_full = statistics.median(x["wall"] for x in full)
    wall_base = statistics.median(x["wall"] for x in base)
    share = statistics.median(x["measures"] / (x["wall"] - x["measures"]) for x in full)
    return {
        "n_agents": N_AGENTS,
        "exposures": EXPOSURES,
        "repeats": repeats,
        "wall_with_measures_s": wall_full,
        "wall_baseline_s": wall_base,
        "measures_s": statistics.median(x["measures"] for x in full),
        "share_in_run": share,
        "ratio_to_baseline": wall_full / wall_base,
        "load_average": os.getloadavg(),
    }


if __name__ == "__main__":
    import json

    print(json.dumps(run(int(sys.argv[1]) if len(sys.argv) > 1 else 3), indent=2))
