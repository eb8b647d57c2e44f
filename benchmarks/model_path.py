"""The model path of a scenario in one process: what ``culture-sim run`` costs per run.

``python -m benchmarks.model_path [SCENARIO] [--repeats N]`` builds, runs and formats every run
of the scenario (``execute_run`` and ``format_run``, what a worker does) and prints the CPU
seconds of all runs (median and spread over the repeats), the microseconds per imitator step
and a digest of the CSV text, so that two versions of the code can be compared on the same
machine (run it once with each ``PYTHONPATH``, alternated) and checked to write the same bytes.
Without a scenario it runs W1-CLI's loose setting (``benchmarks.cli.w1_scenario``). Imports and
numba's kernel loading are left out (one run is made first); figures are not drawn.
"""

from __future__ import annotations

import argparse
import hashlib
import statistics
import tempfile
import time
from pathlib import Path

from .cli import W1_MARGINAL_RUNS, w1_scenario


def measure(scenario: str, repeats: int) -> dict:
    """CPU seconds of all runs of ``scenario`` per repeat, steps, and the output digest."""
    from culture_sim.batch import sweep_of
    from culture_sim.batch.formatting import format_run
    from culture_sim.batch.layout import TableLayout
    from culture_sim.model.model import EXPOSURE_COLUMNS
    from culture_sim.scenario.build import build_model, execute_run

    sweep = sweep_of(scenario)
    layout = TableLayout(tuple(sweep.swept), tuple(EXPOSURE_COLUMNS), sweep.ticks)
    steps = 0
    for spec in sweep.runs:
        model = build_model(spec, collect=False)
        steps += len(model.pop.imitators) * model.total_ticks
    execute_run(sweep.runs[0])  # imports and kernel loading
    times, digest = [], None
    for _ in range(repeats):
        h = hashlib.sha256()
        t = time.process_time()
        for spec in sweep.runs:
            out = format_run(spec, execute_run(spec), layout, 0.0)
            for table in ("exposures", "runs", "ticks", *("diffusion", "fidelity_by_distance")):
                h.update(str(getattr(out, table)).encode())  # str or records.Lines
            h.update(str(out.transmission).encode())
        times.append(time.process_time() - t)
        digest = h.hexdigest()[:16]
    return {"cpu_s": times, "runs": len(sweep.runs), "imitator_steps": steps, "sha256": digest}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m benchmarks.model_path")
    p.add_argument("scenario", nargs="?", help="scenario file (default: W1-CLI loose)")
    p.add_argument("--repeats", type=int, default=3)
    args = p.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        scenario = args.scenario
        if scenario is None:
            scenario = str(Path(tmp) / "w1-loose.yaml")
            Path(scenario).write_text(w1_scenario("loose", W1_MARGINAL_RUNS[0]))
        fig = measure(scenario, args.repeats)
    cpu = fig["cpu_s"]
    per_step = [t / fig["imitator_steps"] * 1e6 for t in cpu]
    print(
        f"{fig['runs']} runs: CPU {statistics.median(cpu):.3f} s (min {min(cpu):.3f}, max "
        f"{max(cpu):.3f}); {statistics.median(per_step):.2f} us per imitator step; "
        f"output sha256 {fig['sha256']}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
