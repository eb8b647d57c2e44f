"""The one argument parser of ``culture-sim``: every subcommand and every option."""

from __future__ import annotations

import argparse

from ..version import __version__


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
