"""The figures of a results folder in one process: what each one costs.

``python benchmarks/figures.py FOLDER [--repeats N]`` (run with the ``PYTHONPATH`` of the
checkout to measure, so that two versions can be compared, alternated, on the same folder)
prints the CPU seconds of the figure imports, of reading the folder and of each figure (drawn
and written as ``culture-sim plot`` writes it), medians over the repeats with their min-max.
The first repeat pays what a fresh ``culture-sim plot`` pays once (fonts, the model's import
and kernel load for a replayed trace); the median is what a figure costs when its set-up is
shared. The files go to a temporary folder.
"""

from __future__ import annotations

import argparse
import importlib
import statistics
import tempfile
import time
from pathlib import Path


def _writer():
    """How the checkout writes a figure (older checkouts: ``savefig`` at 120 dpi)."""
    from culture_sim.figures import core as plots

    save = getattr(plots, "save_figure", None) or getattr(plots, "_save", None)
    return save or (lambda fig, path: fig.savefig(path, dpi=120))


def measure(folder: str, repeats: int) -> dict:
    """CPU seconds of the imports, the reading, and each figure per repeat."""
    c0 = time.process_time()
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.figure  # noqa: F401

    from culture_sim.figures import core as plots

    for mod in plots.FIGURE_MODULES:
        importlib.import_module(mod)
    imports = time.process_time() - c0
    save = _writer()
    reads, per = [], {}
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(repeats):
            c = time.process_time()
            res = plots.load_results(folder)
            reads.append(time.process_time() - c)
            for name, fn in plots.FIGURES.items():
                c = time.process_time()
                fig = fn(res)
                if fig is None:
                    continue
                save(fig, Path(tmp) / f"{name}.png")
                per.setdefault(name, []).append(time.process_time() - c)
    return {"imports": [imports], "read": reads, **per}


def main(argv=None) -> None:
    """Print the figures' costs (CPU seconds: median, min-max, first repeat)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folder")
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args(argv)
    got = measure(args.folder, args.repeats)
    total = 0.0
    for name, xs in got.items():
        med = statistics.median(xs)
        total += med
        print(f"{name:20s} {med:6.3f} ({min(xs):.3f}-{max(xs):.3f}), first {xs[0]:.3f}")
    print(f"{'sum of medians':20s} {total:6.3f}")


if __name__ == "__main__":
    main()
