"""Time to a posterior: the worked study of docs/inference.md, through the command line.

The observations are made once (``culture-sim run`` of
``scenarios/studies/inference_conformity.yaml`` at conformity 3 and noise 0.01), then the
fit (``culture-sim infer``, the scenario's own settings) is timed on one worker
(``--workers 1``) and on the default pool (every core), alternated ``repeats`` times. Each
command runs as a child process (``python -m culture_sim``); the figures are its wall
seconds, the CPU seconds of its process tree (``RUSAGE_CHILDREN``), the runs used and the
generations (from its manifest), and the 95 % intervals it reports, with the load average
before and after (the machine is shared: wall times on a busy machine mostly measure the
others). The result is written as JSON to ``--out`` (default
``benchmarks/infer_results.json``) and printed.

Run: ``python -m benchmarks.bench_infer [--repeats 1] [--out FILE] [--keep DIR]``.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
STUDY = ROOT / "scenarios" / "studies" / "inference_conformity.yaml"
TRUTH = ["--set", "transmission.conformity=3", "--set", "transmission.noise=0.01"]
SETTINGS = {"one worker": ["--workers", "1"], "default pool": []}


def _command(args: list[str]) -> dict:
    """Run ``python -m culture_sim ARGS``; its wall and CPU seconds."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "culture_sim", *args], check=True, cwd=ROOT)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return {"wall_s": round(wall, 2), "cpu_s": round(cpu, 2)}


def _posterior(folder: Path) -> dict:
    import pandas as pd
    from pyabc.weighted_statistics import weighted_quantile

    post = pd.read_csv(folder / "posterior.csv")
    last = post[post["generation"] == post["generation"].max()]
    w = last["weight"].to_numpy()
    out = {}
    for path in ("transmission.conformity", "transmission.noise"):
        x = last[path].to_numpy()
        out[path] = [round(float(weighted_quantile(x, w, alpha=a)), 4) for a in (0.025, 0.975)]
    return out


def run(repeats: int, keep: str | None = None) -> dict:
    """Make the observations once, then time each setting ``repeats`` times, alternated.

    ``keep``: a folder to keep the observations and the fits in (default a temporary one).
    """
    result = {"load_before": os.getloadavg(), "cores": os.cpu_count(), "settings": {}}
    with tempfile.TemporaryDirectory() as scratch:
        tmp = keep or scratch
        observed = Path(tmp) / "observed"
        _command(["run", str(STUDY), "--out", str(observed), "--quiet", "--no-plots", *TRUTH])
        for k in range(repeats):
            for name, extra in SETTINGS.items():
                out = Path(tmp) / f"fit-{k}-{name.replace(' ', '-')}"
                timing = _command(
                    [
                        "infer",
                        str(STUDY),
                        "--out",
                        str(out),
                        "--quiet",
                        "--set",
                        f"inference.observed={observed}",
                        *extra,
                    ]
                )
                manifest = json.loads((out / "manifest.json").read_text())
                timing.update(
                    runs=manifest["runs"]["total"],
                    generations=manifest["runs"]["generations"],
                    workers=manifest["engine"].get("workers"),
                    interval_95=_posterior(out),
                )
                result["settings"].setdefault(name, []).append(timing)
    result["load_after"] = os.getloadavg()
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=1)
    parser.add_argument("--out", default=str(HERE / "infer_results.json"))
    parser.add_argument("--keep", default=None, help="keep the folders in this folder")
    args = parser.parse_args()
    result = run(args.repeats, args.keep)
    text = json.dumps(result, indent=2)
    Path(args.out).write_text(text + "\n")
    print(text)


if __name__ == "__main__":
    main()
