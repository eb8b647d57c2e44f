"""Record the results of every scenario in ``scenarios/`` as golden fixtures.

Run once, from the repository root, on the commit *before* a change that must not change
results; ``tests/test_golden.py`` then compares every later version against these files::

    python tests/golden/make_golden.py

Tables added later are recorded beside the existing fixtures, which stay as they are, by naming
them (and, optionally, the scenarios by file stem)::

    python tests/golden/make_golden.py --tables acquisitions.csv traditions.csv -- chain ring

Each scenario is run on the compiled engine with one worker and no figures; its tables
(``runs.csv`` without ``wall_s``, ``exposures.csv`` and, where written, ``ticks.csv``) are stored
gzipped under ``tests/golden/<scenario file stem>/``. Later versions may add columns: the test
compares the columns recorded here, value by value as text.
"""

from __future__ import annotations

import argparse
import gzip
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
HERE = Path(__file__).resolve().parent
TABLES = ("runs.csv", "exposures.csv", "ticks.csv")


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
    tables = tuple(args.tables) if args.tables else TABLES
    for scenario in chosen:
        dest = HERE / scenario.stem
        if not args.tables:  # a full recording replaces the scenario's fixtures
            shutil.rmtree(dest, ignore_errors=True)
        dest.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory() as tmp:
            out = Path(tmp) / "out"
            run(scenario, out, "--set", "engine=fast")
            for table in tables:
                if (out / table).exists():
                    with (
                        open(out / table, "rb") as src,
                        gzip.GzipFile(dest / f"{table}.gz", "wb", mtime=0) as dst,
                    ):
                        shutil.copyfileobj(src, dst)
        print(f"{scenario}: recorded {', '.join(tables)}")


if __name__ == "__main__":
    main()
