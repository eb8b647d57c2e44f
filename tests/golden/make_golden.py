"""Record the results of the shipped scenarios in ``scenarios/`` as golden fixtures.

Run from the repository root, on the commit *before* a change that must not change results;
``tests/test_golden.py`` then compares every later version against these files::

    python tests/golden/make_golden.py                   # every scenario
    python tests/golden/make_golden.py chain turnover    # only these (file stems)

Each scenario is run on the compiled engine with one worker and no figures; every CSV table
it writes (``runs.csv`` without ``wall_s``, ``exposures.csv``, ``ticks.csv``, ``points.csv``,
``diffusion.csv``, ...) is stored gzipped under ``tests/golden/<scenario file stem>/``, with
``provenance.json`` beside them: the commit, the package and library versions, and the
replicate count used. Large studies are recorded with fewer replicates (:data:`REPLICATES`;
replicate seeds do not depend on the count) and only their ``runs.csv`` where the other tables
would be large (:data:`RUNS_ONLY`). Later versions may add columns and tables: the test
compares what is recorded here, value by value as text.

Tables added later can be recorded beside the existing fixtures, which stay as they are::

    python tests/golden/make_golden.py --tables acquisitions.csv traditions.csv -- chain ring
"""

from __future__ import annotations

import argparse
import gzip
import json
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
HERE = Path(__file__).resolve().parent
#: Replicates recorded for the large studies (the others: the scenario's own count).
REPLICATES = {
    "emergence_rings": 2,
    "fidelity_chain": 2,
    "topology": 2,
    "karate_one_tradition": 2,
    "karate_two_traditions": 2,
    "two_communities": 2,
    "conformity": 2,
    "fig10_correspondence": 2,
    "granularity": 2,
    "history": 2,
    "inference_conformity": 2,
    "noise_chain": 2,
    "prestige": 2,
    "traits_conformity": 2,
    "traits_side_by_side": 2,
    "turnover": 2,
}
#: Studies recorded by their runs.csv alone (sobol_s7: 12,288 runs; its exposures.csv would be
#: 7 MB gzipped, and runs.csv pins every run's point and seed).
RUNS_ONLY = {"sobol_s7"}


def scenario_files() -> list[Path]:
    """Every scenario file shipped in ``scenarios/`` (sorted, relative to the root)."""
    return sorted(p.relative_to(ROOT) for p in (ROOT / "scenarios").rglob("*.yaml"))


def run(scenario: Path, out: Path, *extra: str) -> None:
    """Run one scenario through the command line into ``out``."""
    cmd = [
        sys.executable,
        "-m",
        "culture_sim",
        "run",
        str(ROOT / scenario),
        "--out",
        str(out),
        "--workers",
        "1",
        "--quiet",
        "--set",
        "output.figures=false",
        *extra,
    ]
    subprocess.run(cmd, check=True, cwd=ROOT)


def provenance(replicates: int | None) -> dict:
    """The commit and versions the fixtures are recorded at."""
    import importlib.metadata as md
    import platform

    def version(name: str) -> str | None:
        try:
            return md.version(name)
        except md.PackageNotFoundError:
            return None

    commit = subprocess.run(
        ["git", "rev-parse", "HEAD"], capture_output=True, text=True, cwd=ROOT
    ).stdout.strip()
    return {
        "commit": commit or None,
        "python": platform.python_version(),
        "versions": {n: version(n) for n in ("culture-sim", "numpy", "numba", "mesa", "networkx")},
        "replicates": replicates,
    }


def record(scenario: Path, tables: tuple[str, ...] | None = None) -> None:
    """Run ``scenario`` and store its tables under ``tests/golden/<stem>/``.

    ``tables``: only these, beside the fixtures already there (default: every CSV table the
    run writes, replacing the scenario's fixtures).
    """
    dest = HERE / scenario.stem
    replicates = REPLICATES.get(scenario.stem)
    if tables is not None:  # beside the recorded fixtures: with their replicate count
        recorded = dest / "provenance.json"
        replicates = None
        if recorded.exists():
            replicates = json.loads(recorded.read_text()).get("replicates")
    extra = ["--set", "engine=fast"]
    if replicates is not None:
        extra += ["--set", f"replicates={replicates}"]
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "out"
        run(scenario, out, *extra)
        if tables is None:
            shutil.rmtree(dest, ignore_errors=True)
            written = sorted(p.name for p in out.glob("*.csv"))
            tables = ("runs.csv",) if scenario.stem in RUNS_ONLY else tuple(written)
        dest.mkdir(parents=True, exist_ok=True)
        for table in tables:
            if (out / table).exists():
                with (
                    open(out / table, "rb") as src,
                    gzip.GzipFile(dest / f"{table}.gz", "wb", mtime=0) as dst,
                ):
                    shutil.copyfileobj(src, dst)
    (dest / "provenance.json").write_text(json.dumps(provenance(replicates), indent=2) + "\n")
    print(f"{scenario}: recorded {', '.join(tables)}")


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description="Record the golden fixtures.")
    parser.add_argument(
        "--tables",
        nargs="+",
        help="record only these tables (e.g. acquisitions.csv), keeping the other fixtures",
    )
    parser.add_argument("scenarios", nargs="*", help="scenario file stems (default: all)")
    args = parser.parse_args(argv)
    chosen = scenario_files()
    if args.scenarios:
        stems = {p.stem: p for p in chosen}
        unknown = sorted(set(args.scenarios) - set(stems))
        if unknown:
            parser.error(f"no scenario named {', '.join(unknown)}")
        chosen = [stems[s] for s in args.scenarios]
    for scenario in chosen:
        record(scenario, tuple(args.tables) if args.tables else None)


if __name__ == "__main__":
    main()
