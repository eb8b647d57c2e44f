"""The commands that check or run a scenario: run, validate, schema, infer, view, reproduce.

Each imports the layers it uses (and YAML) when it runs, not when this module is imported, so
that ``culture-sim --help`` loads none of them and ``validate`` neither the batch layer, Mesa,
pandas nor the figures (the package's doc; docs/architecture.md, Imports).
"""

from __future__ import annotations

import importlib
import json
import socket
import sys

from .exits import EXIT_LOST, EXIT_OK, EXIT_WRITE, CommandError


def _load(path: str | None, overrides: list[str], check: bool = True):
    from ..scenario.load import EMBEDDED_DEFAULT, load_scenario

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
    from ..batch.errors import BatchError, ResultsWriteError, SchedulerLost
    from ..run import run_scenario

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

    from ..scenario.parts import parts_of_run
    from ..scenario.runs import count_points, expand_runs
    from ..scenario.schema import Scenario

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
    from ..scenario.schema import json_schema

    print(json.dumps(json_schema(), indent=2))
    return EXIT_OK


def _cmd_infer(args) -> int:
    if args.workers is not None and args.workers < 1:
        raise CommandError("--workers: expected an integer >= 1")
    if args.scheduler and args.scheduler_file:
        raise CommandError("give --scheduler or --scheduler-file, not both")
    from ..batch.errors import BatchError
    from ..inference.abc import infer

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


COMMANDS = {
    "run": _cmd_run,
    "validate": _cmd_validate,
    "schema": _cmd_schema,
    "infer": _cmd_infer,
    "view": _cmd_view,
    "reproduce": _cmd_reproduce,
}
"""Each command of this module by its name: a function of the parsed arguments -> exit code."""
