"""The commands that read a results folder (or your data): plot, analyse, nbda.

Each imports the layers it uses when it runs, not when this module is imported, so that
``culture-sim --help`` and ``validate`` load none of them (docs/architecture.md, Imports).
"""

from __future__ import annotations

import sys
from pathlib import Path

from ..scenario.errors import ScenarioError
from .exits import EXIT_FAILED_RUNS, EXIT_OK, EXIT_WRITE, CommandError


def _note(text: str) -> None:
    print(f"culture-sim: {text}", file=sys.stderr, flush=True)


def _cmd_plot(args) -> int:
    from ..batch.errors import ResultsFolderError
    from ..batch.lock import FolderLock

    out = Path(args.dir)
    if not any((out / f"exposures.{ext}").is_file() for ext in ("csv", "parquet")):
        raise CommandError(
            f"{out}: expected a results folder with exposures.csv (written by culture-sim run)"
        )
    try:
        lock = FolderLock(
            out,
            wait=args.wait,
            waiting=lambda holder: _note(f"waiting for {holder} to finish writing {out}"),
            then="and plot again, or give --wait to wait for it",
        )
    except ResultsFolderError as e:
        raise CommandError(str(e)) from None
    except OSError as e:
        raise CommandError(f"{out}: cannot lock the folder to draw into it ({e})") from None
    try:
        return _plot_locked(out)
    finally:
        lock.release()


def _plot_locked(out) -> int:
    """``culture-sim plot`` once the folder is locked: say if it is incomplete, draw."""
    from ..batch.frames import read_table
    from ..batch.manifest import incomplete, read_manifest
    from ..figures.core import plot_results

    try:
        recorded = len(read_table(out, "runs", columns=["run_id"]))
    except (FileNotFoundError, ValueError, KeyError):
        recorded = 0
    state = incomplete(read_manifest(out), recorded)
    if state:
        _note(f"{out}: {state}; the figures show the runs recorded")
    written = plot_results(out)
    for path in written:
        print(path)
    if not written:
        print(f"culture-sim: no figure of {out} could be drawn", file=sys.stderr)
        return EXIT_FAILED_RUNS
    return EXIT_OK


def _cmd_analyse(args) -> int:
    from ..analysis import SEED, AnalysisError, analyse

    seed = SEED if args.seed is None else _whole(args.seed, "--seed")
    try:
        files = analyse(args.dir, args.measure or None, seed=seed, wait=args.wait, note=_note)
    except AnalysisError as e:
        raise CommandError(str(e)) from None
    for path in files.values():
        print(path)
    return EXIT_OK


def _whole(text: str, option: str) -> int:
    """A whole number >= 0 given on the command line."""
    try:
        value = int(text)
    except ValueError:
        value = -1
    if value < 0:
        raise CommandError(f"{option}: expected a whole number >= 0, got {text!r}")
    return value


def _cmd_nbda(args) -> int:
    if (args.folder is None) == (args.acquisitions is None):
        raise CommandError("give a results FOLDER, or --acquisitions CSV with --network EDGES")
    if args.acquisitions is not None and args.network is None:
        raise CommandError("--acquisitions needs --network EDGES")
    if args.folder is not None and (args.network or args.end is not None or args.undirected):
        raise CommandError("--network, --end and --undirected go with --acquisitions")
    from ..inference.nbda import run_nbda

    try:
        written = run_nbda(
            args.folder,
            acquisitions=args.acquisitions,
            network=args.network,
            out=args.out,
            end=args.end,
            undirected=args.undirected,
            ties=args.ties,
            plots=not args.no_plots,
        )
    except ScenarioError as e:
        raise CommandError(str(e)) from None
    except OSError as e:
        print(f"culture-sim: error: could not write the results: {e}", file=sys.stderr)
        return EXIT_WRITE
    for path in written:
        print(path)
    return EXIT_OK


COMMANDS = {
    "plot": _cmd_plot,
    "analyse": _cmd_analyse,
    "nbda": _cmd_nbda,
}
"""Each command of this module by its name: a function of the parsed arguments -> exit code."""
