"""Cost of the ALICE options beyond the 2004 paper (alice.granularity, correspondence, history).

Setting: W1's (one demonstrator on pattern (c), one [20,20,20] imitator, 1/2 action + 1/2
state, looseness 0.1, synchronised), 10 exposures, one proposal per decision. Figures are
medians over ``repeats`` runs, each a fresh model; the baselines are measured in the same
process, alternated with the others, so the ratios compare runs made under the same load.

- ``granularity_fast_engine``: CPU microseconds per *model action* (one tick of the
  imitator's windows) at granularity ``k = 1, 2, 4, 8`` (path and end match) on the compiled
  engine, of the engine alone (``engine.run``, where granularity's work is) and of the whole
  run, and ``ratio_k = cost_k / cost_1`` of each; the issue's bound is ``ratio_k <= k``.
- ``granularity_reference_engine``: the same on the reference engine (whole run).
- ``fast_options``: CPU microseconds per imitator step on the compiled engine for the
  default and for ``mirror``, a full 3 x 3 matrix, history 1 and 3, and the ratio of each to
  the default.

Run: ``python -m benchmarks --only ALICE-OPTIONS --no-extra`` (into ``results.json`` under
``alice_options``) or ``python -m benchmarks.bench_alice_options`` (prints JSON).
"""

from __future__ import annotations

import json
import os
import statistics
import time

REPEATS = 5
EXPOSURES = 10
GRANULARITIES = (1, 2, 4, 8)


def _once(engine: str, seed: int, **alice) -> tuple[float, float]:
    """CPU seconds per imitator window tick of one run: the whole run, the engine alone."""
    from benchmarks.workloads import w1_specs
    from culture_sim.alice.settings import AliceSettings
    from culture_sim.model.agents import AgentSpec
    from culture_sim.model.model import CultureModel

    specs, g = w1_specs("loose")
    imi = specs[1]
    specs[1] = AgentSpec(imi.id, imi.lengths, alice=AliceSettings.of(imi.alice, **alice))
    m = CultureModel(specs, g, exposures=EXPOSURES, engine=engine, rng=seed, measures=False)
    assert m.engine.name == engine
    step, spent = m.engine.run, [0.0]

    def timed(t0, t1, uniforms):
        c = time.process_time()
        out = step(t0, t1, uniforms)
        spent[0] += time.process_time() - c
        return out

    m.engine.run = timed
    c = time.process_time()
    m.run()
    ticks = EXPOSURES * m.T
    return (time.process_time() - c) / ticks, spent[0] / ticks


def _median_us(xs) -> float:
    return float(statistics.median(xs)) * 1e6


def _granularity(engine: str) -> dict:
    """The granularity cases on ``engine``: ``{name: (engine, alice overrides)}``."""
    cases = {f"{engine}_k{k}_path": (engine, {"granularity": k}) for k in GRANULARITIES}
    for k in GRANULARITIES[1:]:
        cases[f"{engine}_k{k}_end"] = (engine, {"granularity": {"model": k, "match": "end"}})
    return cases


def _ratios(us: dict, engine: str, part: int) -> dict:
    """``cost_k / cost_1`` of the granularity cases of ``engine`` (part 0: run, 1: engine)."""
    base = us[f"{engine}_k1_path"][part]
    return {
        k.split("_", 1)[1]: v[part] / base
        for k, v in us.items()
        if k.startswith(f"{engine}_k") and k != f"{engine}_k1_path"
    }


def _bounded(ratios: dict) -> bool:
    """Whether every ``ratio_k <= k``."""
    return all(r <= int(k[1:].split("_")[0]) for k, r in ratios.items())


def run(repeats: int = REPEATS) -> dict:
    """The figures described in the module docstring."""
    load_before = os.getloadavg()
    _once("fast", 0)  # compiled kernels from the cache (with and without segments)
    _once("fast", 0, granularity=2)
    cases = {**_granularity("fast"), **_granularity("reference")}
    fast = {
        "default": {},
        "mirror": {"correspondence": "mirror"},
        "matrix": {"correspondence": {"matrix": [[1, 1, 0], [0, 1, 1], [0, 1, 1]]}},
        "history1": {"history": 1},
        "history3": {"history": 3},
    }
    cases.update({f"fast_{k}": ("fast", v) for k, v in fast.items()})
    times: dict[str, list[tuple[float, float]]] = {k: [] for k in cases}
    for r in range(repeats):  # alternate the cases within each repeat
        for name, (engine, alice) in cases.items():
            times[name].append(_once(engine, r, **alice))
    us = {
        k: (_median_us([x[0] for x in v]), _median_us([x[1] for x in v])) for k, v in times.items()
    }
    gfast = {
        "engine_cpu_us_per_model_action": {
            k.split("_", 1)[1]: v[1] for k, v in us.items() if k.startswith("fast_k")
        },
        "engine_ratio_to_k1": _ratios(us, "fast", 1),
        "whole_run_cpu_us_per_model_action": {
            k.split("_", 1)[1]: v[0] for k, v in us.items() if k.startswith("fast_k")
        },
        "whole_run_ratio_to_k1": _ratios(us, "fast", 0),
    }
    gfast["within_bound"] = _bounded(gfast["engine_ratio_to_k1"]) and _bounded(
        gfast["whole_run_ratio_to_k1"]
    )
    gref = {
        "cpu_us_per_model_action": {
            k.split("_", 1)[1]: v[0] for k, v in us.items() if k.startswith("reference_k")
        },
        "ratio_to_k1": _ratios(us, "reference", 0),
    }
    gref["within_bound"] = _bounded(gref["ratio_to_k1"])
    opts = {k: us[f"fast_{k}"][0] for k in fast}
    return {
        "repeats": repeats,
        "granularity_fast_engine": gfast,
        "granularity_reference_engine": gref,
        "fast_options_cpu_us_per_step": opts,
        "fast_options_ratio_to_default": {k: v / opts["default"] for k, v in opts.items()},
        "load_average_before": load_before,
        "load_average_after": os.getloadavg(),
    }


if __name__ == "__main__":
    print(json.dumps(run(), indent=2))
