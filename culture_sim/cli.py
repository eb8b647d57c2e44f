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

:func:`build_parser` is the one argument parser of the package: every subcommand and every
option is parsed here, and the layers below take plain arguments (``python -m
culture_sim.batch`` is another name for ``culture-sim run``). Exit codes (docs/results.md,
docs/reliability.md): 0 success; 1 some runs failed (the others were written), or ``plot``
drew no figure; 2 the scenario or the command line is invalid (nothing written, no
traceback); 3 the results could not be written (disk full, permissions: the message names
the path; what was written stays resumable); 4 the Dask scheduler went away mid-sweep (the
finished runs are kept, ``--resume`` completes them); 128 + N stopped by signal N (SIGINT 130,
SIGTERM 143, SIGHUP 129; the folder is resumable).

Each command imports the layers it uses (and YAML) when it runs, not this module: so
``culture-sim --help`` loads none of them, and ``culture-sim validate`` neither the batch
layer, pandas nor the figures (``culture_sim.batch`` loads its runner on import, which is why
even :class:`~culture_sim.batch.safe_io.PlantedLinkError` is imported in :func:`main`).
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import socket
import sys
from pathlib import Path

from .scenario.errors import ScenarioError
from .version import __version__

__all__ = ["main", "build_parser"]

EXIT_OK, EXIT_FAILED_RUNS, EXIT_INVALID, EXIT_WRITE, EXIT_LOST = 0, 1, 2, 3, 4


class CommandError(Exception):
    """An invalid command line or environment (exit code 2)."""


def _error(message: str) -> int:
    print(f"culture-sim: error: {message}", file=sys.stderr)
    return EXIT_INVALID


def _add_set(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="PATH=VALUE",
        help="override one value before validation, e.g. alice.looseness=0.2 "
        "(the value is read as YAML; repeatable)",
    )


def _add_wait(p) -> None:
    p.add_argument(
        "--wait",
        action="store_true",
        help="if a run is still writing the folder, wait for it to end (default: refuse)",
    )


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``culture-sim``."""
    parser = argparse.ArgumentParser(
        prog="culture-sim",
        description="ALICE imitation and cultural transmission among Rabit arms.",
        epilog="Exit codes: 0 success, 1 some runs failed, 2 invalid scenario or command "
        "line, 3 results could not be written, 4 the Dask scheduler was lost mid-sweep, "
        "128+N stopped by signal N.",
    )
    parser.add_argument("--version", action="version", version=f"culture-sim {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for add in (
        _add_run,
        _add_validate,
        _add_schema,
        _add_plot,
        _add_analyse,
        _add_infer,
        _add_view,
        _add_reproduce,
        _add_nbda,
    ):
        add(sub)
    return parser


def _add_run(sub) -> None:
    p = sub.add_parser(
        "run",
        help="run every replicate of every sweep point",
        description="Run a scenario; write exposures.csv, runs.csv (ticks.csv), "
        "manifest.json and figures/ into the results folder.",
    )
    p.add_argument(
        "scenario",
        nargs="?",
        default=None,
        help="scenario file (default: the embedded quickstart, a 3-2-3 chain)",
    )
    p.add_argument(
        "--out",
        default=None,
        metavar="DIR",
        help="results folder (default reports/<scenario name>/)",
    )
    _add_run_execution(p)
    p.add_argument("--quiet", action="store_true", help="no progress bar and no summary")
    p.add_argument(
        "--no-plots", action="store_true", help="do not draw figures/ (culture-sim plot can, later)"
    )
    p.add_argument(
        "--sweep",
        default=None,
        metavar="MODULE:FUNCTION",
        help="a Python function returning a culture_sim.batch.Sweep, instead of a scenario file",
    )
    _add_set(p)


def _add_run_execution(p) -> None:
    """``run``'s options of how the runs execute: where, resuming a folder, a time limit."""
    p.add_argument(
        "--workers",
        type=int,
        default=None,
        metavar="N",
        help="local worker processes (default: every core)",
    )
    p.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="run on a Dask cluster (tcp://host:8786; needs the [dask] extra)",
    )
    p.add_argument(
        "--scheduler-file",
        default=None,
        metavar="FILE",
        help="a Dask scheduler file, instead of --scheduler",
    )
    p.add_argument("--resume", action="store_true", help="complete an interrupted results folder")
    p.add_argument(
        "--run-timeout",
        type=float,
        default=None,
        metavar="SECONDS",
        help="stop a run that takes longer and record it as failed (default: no limit)",
    )


def _add_validate(sub) -> None:
    p = sub.add_parser("validate", help="check a scenario and print what it would run")
    p.add_argument("scenario", help="scenario file")
    _add_set(p)


def _add_schema(sub) -> None:
    sub.add_parser("schema", help="print the JSON Schema of scenario files")


def _add_plot(sub) -> None:
    p = sub.add_parser("plot", help="(re)draw the figures of a results folder")
    p.add_argument("dir", help="a results folder written by culture-sim run")
    _add_wait(p)


def _add_analyse(sub) -> None:
    p = sub.add_parser(
        "analyse",
        help="statistics of a results folder: summary, comparisons, sensitivity, report",
        description="Write summary.csv, comparisons.csv, sensitivity.csv (Sobol and Morris "
        "designs) and report.md with its figures into a results folder.",
    )
    p.add_argument("dir", help="a results folder written by culture-sim run")
    p.add_argument(
        "--measure",
        action="append",
        default=[],
        metavar="M",
        help="a measure to analyse (repeatable; default: every measure of the folder)",
    )
    p.add_argument(
        "--seed",
        default=None,
        metavar="N",
        help="seed of every bootstrap (default 2004): the same folder and seed give the same bytes",
    )
    _add_wait(p)


def _add_infer(sub) -> None:
    p = sub.add_parser(
        "infer",
        help="fit a scenario's inference: parameters to observed data (ABC-SMC)",
        description="Write posterior.csv, abc.db, manifest.json, report.md and figures/ into "
        "the results folder (default reports/<scenario name>-infer/).",
    )
    p.add_argument("scenario", help="scenario file with an inference: block")
    p.add_argument("--out", default=None, metavar="DIR", help="results folder")
    p.add_argument(
        "--workers",
        type=int,
        default=None,
        metavar="N",
        help="local worker processes (default: every core; 1 runs in this process)",
    )
    p.add_argument("--scheduler", default=None, metavar="ADDRESS", help="a Dask cluster")
    p.add_argument("--scheduler-file", default=None, metavar="FILE", help="a Dask scheduler file")
    p.add_argument("--resume", action="store_true", help="continue a stopped inference")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    p.add_argument("--no-plots", action="store_true", help="do not draw figures/")
    _add_set(p)


def _add_view(sub) -> None:
    p = sub.add_parser("view", help="watch a scenario's model learn in the browser")
    p.add_argument("scenario", help="scenario file")
    p.add_argument("--port", type=int, default=8765, help="port on 127.0.0.1 (default 8765)")


def _add_reproduce(sub) -> None:
    p = sub.add_parser(
        "reproduce",
        help="rerun the paper's experiments",
        description="Rerun the paper's experiments (scenarios/paper/) and write the "
        "reproduction report (docs/reproduction.md) with its figures.",
    )
    p.add_argument(
        "--out",
        default=None,
        metavar="DIR",
        help="results folder (default reports/paper, or reports/paper-quick with --quick)",
    )
    p.add_argument(
        "--quick",
        action="store_true",
        help="reduced runs; the report goes to OUT/reproduction.md instead of docs/",
    )
    p.add_argument(
        "--docs",
        default=None,
        metavar="DIR",
        help="where the report goes (default docs/, or OUT with --quick)",
    )
    p.add_argument(
        "--workers", type=int, default=None, metavar="N", help="worker processes (default: all)"
    )
    p.add_argument(
        "--engine",
        choices=("auto", "fast", "reference"),
        default=None,
        help="the model engine of every run (default: the scenarios', auto)",
    )
    p.add_argument("--only", nargs="*", default=None, metavar="KEY", help="experiments to run")
    p.add_argument("--analyse-only", action="store_true", help="reuse the tables in OUT")
    p.add_argument(
        "--scenarios",
        default=None,
        metavar="DIR",
        help="folder of the paper's scenarios (default scenarios/paper in the current directory)",
    )


def _add_nbda(sub) -> None:
    p = sub.add_parser(
        "nbda",
        help="network-based diffusion analysis (OADA, TADA) of a results folder or your data",
        description="Fit the social transmission rate s (OADA and TADA, with its profile-"
        "likelihood 95 percent interval and AICc against the asocial model) and write nbda.csv and "
        "nbda.md (docs/nbda.md).",
    )
    p.add_argument("folder", nargs="?", default=None, help="a results folder of culture-sim run")
    p.add_argument(
        "--acquisitions", default=None, metavar="CSV", help="individual,time (or order) CSV"
    )
    p.add_argument(
        "--network", default=None, metavar="EDGES", help="edge list (u v [weight]) or GraphML"
    )
    p.add_argument(
        "--out", default=None, metavar="DIR", help="output folder (default: the data's folder)"
    )
    p.add_argument("--end", type=float, default=None, metavar="T", help="end of the observation")
    p.add_argument(
        "--undirected", action="store_true", help="edge-list edges go both ways (association)"
    )
    p.add_argument(
        "--ties",
        choices=("apart", "together"),
        default=None,
        help="individuals recorded at the same time did not learn from each other (apart; "
        "default for your data) or did (together; default for a results folder)",
    )
    p.add_argument("--no-plots", action="store_true", help="do not draw nbda_profile.png")


# --- commands -------------------------------------------------------------------------------
def _load(path: str | None, overrides: list[str], check: bool = True):
    from .scenario.load import EMBEDDED_DEFAULT, load_scenario

    return load_scenario(path or EMBEDDED_DEFAULT, overrides, check=check)


def _load_sweep(spec: str):
    """``MODULE:FUNCTION`` -> the :class:`~culture_sim.batch.Sweep` the function returns."""
    mod, _, fn = spec.partition(":")
    if not mod or not fn:
        raise CommandError(f"--sweep: expected MODULE:FUNCTION, got {spec!r}")
    try:
        return getattr(importlib.import_module(mod), fn)()
    except (ImportError, AttributeError) as e:
        raise CommandError(f"--sweep {spec}: {e}") from None


def _cmd_run(args) -> int:
    if args.workers is not None and args.workers < 1:
        raise CommandError("--workers: expected an integer >= 1")
    if args.scheduler and args.scheduler_file:
        raise CommandError("give --scheduler or --scheduler-file, not both")
    if args.run_timeout is not None and not 0 < args.run_timeout < float("inf"):
        raise CommandError(f"--run-timeout: expected seconds > 0, got {args.run_timeout:g}")
    if args.sweep and args.scenario:
        raise CommandError("give a scenario file or --sweep, not both")
    if args.sweep:
        scenario, overrides, plots = _load_sweep(args.sweep), args.overrides or None, True
    else:
        scenario, overrides = _load(args.scenario, args.overrides), None
        plots = scenario.output.figures
    from .batch.errors import BatchError, ResultsWriteError, SchedulerLost
    from .run import run_scenario

    try:
        summary = run_scenario(
            scenario,
            out_dir=args.out,
            workers=args.workers,
            scheduler=args.scheduler,
            scheduler_file=args.scheduler_file,
            resume=args.resume,
            progress=False if args.quiet else None,
            overrides=overrides,
            plots=plots and not args.no_plots,
            run_timeout=args.run_timeout,
        )
    except ResultsWriteError as e:
        print(f"culture-sim: error: {e}", file=sys.stderr)
        return EXIT_WRITE
    except SchedulerLost as e:
        print(f"culture-sim: error: {e}", file=sys.stderr)
        return EXIT_LOST
    except BatchError as e:
        raise CommandError(str(e)) from None
    if not args.quiet:
        print(summary.table() if hasattr(summary, "table") else summary)
    return int(getattr(summary, "exit_code", EXIT_OK))


def describe(scenario) -> str:
    """What a scenario would run, followed by its content with every default filled in."""
    import yaml

    from .scenario.parts import parts_of_run
    from .scenario.runs import count_points, expand_runs
    from .scenario.schema import Scenario

    runs = expand_runs(scenario)
    first = parts_of_run(Scenario.model_validate(runs[0].scenario), runs[0].seed)
    n_demo = sum(s.is_demonstrator for s in first.specs)
    lines = [
        f"scenario {scenario.name}: valid" + (f" ({scenario.source})" if scenario.source else ""),
        f"  runs: {len(runs)} = {count_points(scenario)} sweep point(s) x {scenario.replicates} "
        "replicate(s)",
        f"  agents: {len(first.specs)} ({n_demo} demonstrator(s)), observation edges: "
        f"{first.graph.number_of_edges()} ({scenario.graph.kind})",
        f"  protocol: {scenario.protocol}, exposures: {scenario.exposures}",
    ]
    if scenario.sweep:
        lines.append("  sweep (full grid, in order):")
        lines += [f"    {p}: {v}" for p, v in scenario.sweep.items()]
    if scenario.design is not None:
        d = scenario.design
        lines.append(
            f"  design: {d.kind}, samples {d.samples}"
            + (" (crossed with the sweep grid)" if scenario.sweep else "")
        )
        lines += [
            f"    {p}: {b.model_dump(exclude_defaults=True)}" for p, b in d.parameters.items()
        ]
    shown = runs[:3]
    for r in shown:
        point = ", ".join(f"{k}={v!r}" for k, v in r.point.items()) or "-"
        lines.append(f"  run {r.run_id}: replicate {r.replicate}, seed {r.seed}, point {point}")
    if len(runs) > len(shown):
        lines.append(f"  ... {len(runs) - len(shown)} more runs")
    lines.append("")
    lines.append("# resolved scenario (every default shown)")
    lines.append(
        yaml.safe_dump(
            scenario.resolved(), sort_keys=False, default_flow_style=None, width=100
        ).rstrip()
    )
    return "\n".join(lines)


def _cmd_validate(args) -> int:
    scenario = _load(args.scenario, args.overrides)
    if scenario.inference is not None:
        _lazy("culture_sim.inference.abc", "inference").plan_inference(scenario)
    print(describe(scenario))
    return EXIT_OK


def _cmd_schema(args) -> int:
    from .scenario.schema import json_schema

    print(json.dumps(json_schema(), indent=2))
    return EXIT_OK


def _note(text: str) -> None:
    print(f"culture-sim: {text}", file=sys.stderr, flush=True)


def _cmd_plot(args) -> int:
    from .batch.errors import ResultsFolderError
    from .batch.lock import FolderLock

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
    from .batch.frames import read_table
    from .batch.manifest import incomplete, read_manifest
    from .figures.core import plot_results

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
    from .analysis import SEED, AnalysisError, analyse

    seed = SEED if args.seed is None else _whole(args.seed, "--seed")
    try:
        files = analyse(args.dir, args.measure or None, seed=seed, wait=args.wait, note=_note)
    except AnalysisError as e:
        raise CommandError(str(e)) from None
    for path in files.values():
        print(path)
    return EXIT_OK


def _cmd_infer(args) -> int:
    if args.workers is not None and args.workers < 1:
        raise CommandError("--workers: expected an integer >= 1")
    if args.scheduler and args.scheduler_file:
        raise CommandError("give --scheduler or --scheduler-file, not both")
    from .batch.errors import BatchError
    from .inference.abc import infer

    try:
        result = infer(
            _load(args.scenario, args.overrides),
            args.out,
            workers=args.workers,
            scheduler=args.scheduler,
            scheduler_file=args.scheduler_file,
            resume=args.resume,
            progress=not args.quiet,
            plots=not args.no_plots,
        )
    except BatchError as e:
        raise CommandError(str(e)) from None
    if not args.quiet:
        print(f"{result.generations} generation(s), {result.runs} runs, {result.wall_s:.1f} s")
        for r in result.summary:
            print(
                f"  {r['parameter']}: median {r['median']:.4g}, 95 % interval "
                f"[{r['low']:.4g}, {r['high']:.4g}]"
            )
        print(f"results {result.out}")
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


def _lazy(module: str, what: str):
    try:
        return importlib.import_module(module)
    except ModuleNotFoundError as e:
        if e.name and (module == e.name or module.startswith(e.name + ".")):
            raise CommandError(f"{what} ({module}) is not available in this version") from None
        raise CommandError(f"{what} needs the package {e.name!r}, which is not installed") from None


def _cmd_view(args) -> int:
    if not 0 < args.port < 65536:
        raise CommandError("--port: expected a port number in 1..65535")
    _load(args.scenario, [])  # an invalid scenario exits 2 before any server starts
    _check_port_free("127.0.0.1", args.port)
    app = _lazy("culture_sim.viz.app", "the browser view")
    try:
        result = app.serve(args.scenario, host="127.0.0.1", port=args.port)
    except RuntimeError as e:  # e.g. the [viz] extra is not installed
        raise CommandError(str(e)) from None
    return int(result) if isinstance(result, int) else EXIT_OK


def _check_port_free(host: str, port: int) -> None:
    """Exit 2 (an invalid command line) at once if ``host:port`` is taken."""
    with socket.socket() as probe:
        try:
            probe.bind((host, port))
        except OSError as e:
            raise CommandError(
                f"--port {port}: the port is in use on {host} ({e.strerror}); choose another"
            ) from None


def _cmd_reproduce(args) -> int:
    if args.workers is not None and args.workers < 1:
        raise CommandError("--workers: expected an integer >= 1")
    mod = _lazy("culture_sim.paper.reproduce", "the paper reproduction")
    known = [e.key for e in getattr(mod, "EXPERIMENTS", []) + getattr(mod, "STUDIES", [])]
    unknown = [k for k in args.only or [] if known and k not in known]
    if unknown:
        raise CommandError(f"--only: unknown experiment {unknown[0]!r}; expected one of {known}")
    result = mod.reproduce(
        out=args.out,
        quick=args.quick,
        docs=args.docs,
        workers=args.workers,
        engine=args.engine,
        only=args.only,
        analyse_only=args.analyse_only,
        scenarios=args.scenarios,
    )
    return int(result) if isinstance(result, int) else EXIT_OK


def _cmd_nbda(args) -> int:
    if (args.folder is None) == (args.acquisitions is None):
        raise CommandError("give a results FOLDER, or --acquisitions CSV with --network EDGES")
    if args.acquisitions is not None and args.network is None:
        raise CommandError("--acquisitions needs --network EDGES")
    if args.folder is not None and (args.network or args.end is not None or args.undirected):
        raise CommandError("--network, --end and --undirected go with --acquisitions")
    from .inference.nbda import run_nbda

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


_COMMANDS = {
    "run": _cmd_run,
    "validate": _cmd_validate,
    "schema": _cmd_schema,
    "plot": _cmd_plot,
    "analyse": _cmd_analyse,
    "infer": _cmd_infer,
    "view": _cmd_view,
    "reproduce": _cmd_reproduce,
    "nbda": _cmd_nbda,
}


def main(argv: list[str] | None = None) -> int:
    """Run the command line; return the exit code."""
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return EXIT_INVALID
    from .batch.safe_io import PlantedLinkError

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
