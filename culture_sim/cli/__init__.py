"""The ``culture-sim`` command line.

::

    culture-sim run [SCENARIO.yaml] [--out DIR] [--workers N] [--scheduler ADDRESS]
                    [--scheduler-file FILE] [--resume] [--set PATH=VALUE ...] [--quiet]
                    [--no-plots] [--sweep MODULE:FUNCTION]
    culture-sim validate SCENARIO.yaml [--set PATH=VALUE ...]
    culture-sim schema
    culture-sim plot DIR
    culture-sim analyse DIR [--measure M ...]
    culture-sim infer SCENARIO.yaml [--out DIR] [--workers N] [--scheduler ADDRESS]
                      [--resume] [--set PATH=VALUE ...] [--quiet] [--no-plots]
    culture-sim view SCENARIO.yaml [--port PORT]
    culture-sim reproduce [--out DIR] [--quick] [--docs DIR] [--workers N] [--engine E]
                          [--only KEY ...] [--analyse-only] [--scenarios DIR]
    culture-sim nbda [FOLDER] [--acquisitions CSV --network EDGES] [--out DIR] [--end T]
                     [--undirected] [--ties apart|together] [--no-plots]

:func:`build_parser` (``parser.py``) is the one argument parser of the package: every
subcommand and every option is parsed there, and the layers below take plain arguments (``python -m
culture_sim.batch`` is another name for ``culture-sim run``). Exit codes (docs/results.md,
docs/reliability.md): 0 success; 1 some runs failed (the others were written), or ``plot``
drew no figure; 2 the scenario or the command line is invalid (nothing written, no
traceback); 3 the results could not be written (disk full, permissions: the message names
the path; what was written stays resumable); 4 the Dask scheduler went away mid-sweep (the
finished runs are kept, ``--resume`` completes them); 128 + N stopped by signal N (SIGINT 130,
SIGTERM 143, SIGHUP 129; the folder is resumable).

The commands that check or run a scenario are in ``run_commands.py``, those that read a
results folder in ``analysis_commands.py``, the exit codes in ``exits.py``; :func:`main` (here)
turns every error into its exit code and a one-line message. Each command imports the layers
it uses (and YAML) when it runs, not this package: so
``culture-sim --help`` loads none of them, and ``culture-sim validate`` neither the batch
layer, pandas nor the figures (``culture_sim.batch`` loads its runner on import, which is why
even :class:`~culture_sim.batch.safe_io.PlantedLinkError` is imported in :func:`main`).
"""

from __future__ import annotations

import os
import sys

from ..scenario.errors import ScenarioError
from . import analysis_commands, run_commands
from .exits import EXIT_INVALID, EXIT_OK, CommandError
from .parser import build_parser
from .run_commands import describe

__all__ = ["main", "build_parser", "describe"]

_COMMANDS = {**run_commands.COMMANDS, **analysis_commands.COMMANDS}


def _error(message: str) -> int:
    print(f"culture-sim: error: {message}", file=sys.stderr)
    return EXIT_INVALID


def main(argv: list[str] | None = None) -> int:
    """Run the command line; return the exit code."""
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return EXIT_INVALID
    from ..batch.safe_io import PlantedLinkError  # here, not at the top: see the module's doc

    try:
        os.getcwd()
    except FileNotFoundError:
        return _error("the current folder no longer exists (it was deleted); cd into a folder")
    try:
        return _COMMANDS[args.command](args)
    except ScenarioError as e:
        return _error(f"invalid scenario\n{e}")
    except PlantedLinkError as e:
        return _error(f"invalid results folder: {e}")
    except CommandError as e:
        return _error(str(e))
    except BrokenPipeError:  # e.g. `culture-sim schema | head`: the reader has gone
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return EXIT_OK
    except KeyboardInterrupt as e:  # a Ctrl+C, or SIGTERM/SIGHUP during a run
        print(f"culture-sim: {str(e) or 'interrupted'}", file=sys.stderr)
        return 128 + getattr(e, "signum", 2)
    except Exception as e:  # noqa: BLE001 - no traceback for users; CULTURE_SIM_DEBUG shows it
        if os.environ.get("CULTURE_SIM_DEBUG"):
            raise
        return _error(f"{type(e).__name__}: {e} (set CULTURE_SIM_DEBUG=1 for the traceback)")
