"""Reproduce the paper: run every experiment of §6-§8 and write the report side by side.

``culture-sim reproduce [--out DIR] [--quick] ...`` calls :func:`reproduce`. It runs each
scenario of ``scenarios/paper/`` through :func:`culture_sim.batch.run_scenario` into
``DIR/<experiment>/`` (default ``reports/paper``), measures every claim of docs/alice.md §9 from
the CSV tables, decides a verdict by explicit rules (each ``analyse_*`` function of
:mod:`culture_sim.paper.claims`), redraws the paper's figures
(:mod:`culture_sim.figures.paper`) and writes ``docs/reproduction.md`` with its figures under
``docs/reproduction/``. The report is generated, never edited by hand. After the paper's
claims it carries the sections of the studies beyond the paper listed in :data:`STUDIES`
(scenarios in ``scenarios/studies/``, run and analysed the same way, without a verdict).

``--quick`` runs reduced versions (fewer replicates and exposures) into
``reports/paper-quick`` and writes its report there, leaving ``docs/`` alone.

Typical use::

    culture-sim reproduce                 # the full reproduction (a few minutes on 2 cores)
    culture-sim reproduce --quick         # a smoke run
    python -m culture_sim.paper.reproduce --only s7_1 --quick
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import csv
import os
import shutil
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from ..batch.executors import process_pool
from ..batch.plan import sweep_of
from ..batch.runner import run_scenario
from ..batch.signals import stop_on_signals
from ..figures import paper as pf
from ..scenario.errors import ScenarioError
from ..scenario.load import load_scenario
from .claims import analyse as analyse_claim
from .report import Reproduction, write_report
from .studies import STUDY_SECTIONS
from .verdicts import (
    CHECK_SEEDS,
    EXPERIMENTS,
    NOT_REPRODUCED,
    PARTLY,
    REPRODUCED,
    SEED_CHECKED,
    STUDIES,
    Claim,
    Experiment,
    share_rule,
)

__all__ = [
    "EXPERIMENTS",
    "STUDIES",
    "Experiment",
    "Claim",
    "reproduce",
    "run_experiments",
    "analyse",
    "write_report",
    "Reproduction",
    "REPRODUCED",
    "PARTLY",
    "NOT_REPRODUCED",
    "share_rule",
]

#: The source checkout this module lives in (an editable install); a regular install has none.
ROOT = Path(__file__).resolve().parents[1]


def paper_scenarios(directory: str | Path | None = None) -> Path:
    """The folder of the paper's scenario files.

    ``directory`` when given, else ``scenarios/paper`` under the current directory (the
    repository's root, where the README's commands run), else the source checkout's.
    """
    candidates = (
        [Path(directory)]
        if directory is not None
        else [Path("scenarios") / "paper", ROOT / "scenarios" / "paper"]
    )
    for folder in candidates:
        if folder.is_dir():
            return folder
    raise ScenarioError(
        "",
        "a folder of the paper's scenarios (run from the repository's "
        "root, or pass --scenarios DIR)",
        file=str(candidates[0]),
    )


# --- running -----------------------------------------------------------------------------------
def load_paper_scenario(
    exp: Experiment,
    quick: bool = False,
    *,
    seed: int | None = None,
    engine: str | None = None,
    directory: str | Path | None = None,
):
    """The experiment's scenario, reduced by its ``quick`` overrides when ``quick``.

    ``replicates=N`` (and ``seed``, ``engine`` when given) are applied to the loaded scenario
    by validating it afresh (``--set`` refuses ``replicates`` and ``seed``: they are fixed per
    run); the other overrides go through ``load_scenario`` like ``--set``.
    """
    sets = [o for o in exp.quick if not o.startswith("replicates=")] if quick else []
    folder = paper_scenarios(directory)
    if exp.folder != "paper":  # a study: the sibling folder (scenarios/studies)
        folder = folder.parent / exp.folder
    scenario = load_scenario(str(folder / exp.file), sets)
    update = {}
    reps = [int(o.split("=", 1)[1]) for o in exp.quick if o.startswith("replicates=")]
    if quick and reps:
        update["replicates"] = reps[0]
    if seed is not None:
        update["seed"] = int(seed)
    if engine is not None:
        update["engine"] = engine
    if update:
        # a fresh validation (model_copy would keep the scenario's cached run list)
        scenario = type(scenario).model_validate(dict(scenario.model_dump(mode="json"), **update))
    return scenario


@dataclass(frozen=True)
class _RunSettings:
    """What every sweep of a reproduction shares.

    Reduced runs or not (``quick``), the model engine (default: the scenarios'), the folder
    of the paper's scenarios (default ``scenarios/paper``).
    """

    quick: bool
    engine: str | None = None
    directory: str | Path | None = None


def _sweeps(exp: Experiment) -> list[tuple[str, int | None]]:
    """``(folder name, master seed)`` of the experiment's sweeps (``None``: the file's seed)."""
    reruns = [(f"{exp.key}-seed{s}", s) for s in CHECK_SEEDS] if exp.key in SEED_CHECKED else []
    return [(exp.key, None), *reruns]


def sweep_cost(exp: Experiment, *, quick: bool = False, directory: str | Path | None = None) -> int:
    """A rough cost of the experiment's sweeps: its agent-ticks, for ordering them.

    Runs x agents x exposures x ticks per exposure, summed over its sweeps; tripled when the
    per-tick table is written (formatting a tick's row costs about what simulating it does,
    and the experiment's analysis reads the rows back and draws from them).
    """
    sc = load_paper_scenario(exp, quick, directory=directory)
    n_runs = sweep_of(sc).n_runs or sc.replicates
    ticks = n_runs * max(len(sc.agents), 1) * sc.exposures * sc.ticks_per_exposure
    return ticks * (3 if sc.output.ticks else 1) * len(_sweeps(exp))


def sweep_order(
    experiments: Sequence[Experiment],
    *,
    quick: bool = False,
    directory: str | Path | None = None,
) -> list[tuple[Experiment, str]]:
    """``(experiment, folder name)`` of every sweep, the costliest experiments first.

    An experiment's reruns under other master seeds follow it. Handing a pool the long
    sweeps first leaves the short ones to keep its cores busy at the end.
    """
    cost = {e.key: sweep_cost(e, quick=quick, directory=directory) for e in experiments}
    ranked = sorted(experiments, key=lambda e: -cost[e.key])  # stable: ties keep their order
    return [(e, name) for e in ranked for name, _ in _sweeps(e)]


def _run_sweep(
    exp: Experiment,
    name: str,
    seed: int | None,
    out: Path,
    *,
    settings: _RunSettings,
    executor: cf.Executor | None,
    workers: int | None,
):
    """Run one of the experiment's sweeps into ``out/<name>``; return its summary."""
    folder = out / name
    if folder.exists():
        if seed is None and not (folder / "manifest.json").exists() and any(folder.iterdir()):
            raise SystemExit(
                f"culture-sim reproduce: {folder} is not a results folder; refusing to overwrite it"
            )
        shutil.rmtree(folder)
    return run_scenario(
        load_paper_scenario(
            exp,
            settings.quick,
            seed=seed,
            engine=settings.engine,
            directory=settings.directory,
        ),
        folder,
        executor,
        workers=workers if executor is None else None,
        progress=False,
    )


def _log_sweep(log: Callable, key: str, summary, seconds: float) -> None:
    log(f"  {key:18s} {summary.ok}/{summary.total} runs ok  {seconds:6.1f} s")
    if summary.failed:
        log(f"  {key}: failed runs {summary.failures}")


def run_experiments(
    experiments: Sequence[Experiment],
    out: Path,
    *,
    quick: bool,
    executor: cf.Executor | None = None,
    engine: str | None = None,
    log: Callable = print,
    directory: str | Path | None = None,
    workers: int | None = None,
) -> dict:
    """Run each experiment's scenario into ``out/<key>``; return ``{key: wall seconds}``.

    The experiments of :data:`SEED_CHECKED` also run under each of :data:`CHECK_SEEDS` into
    ``out/<key>-seed<N>``. One sweep after the other; without an ``executor``, each sweep
    runs on ``workers`` local processes (``1``: in this process; default: the runner's).
    """
    settings = _RunSettings(quick, engine, directory)
    times = {}
    for exp in experiments:
        t0 = time.monotonic()
        summaries = [
            _run_sweep(exp, name, seed, out, settings=settings, executor=executor, workers=workers)
            for name, seed in _sweeps(exp)
        ]
        times[exp.key] = time.monotonic() - t0
        _log_sweep(log, exp.key, summaries[0], times[exp.key])
    return times


def _drive_sweeps(
    order: Sequence[tuple[Experiment, str]],
    out: Path,
    pool: cf.Executor,
    then: Callable[[Experiment], None],
    *,
    settings: _RunSettings,
    drivers: int,
    log: Callable = print,
) -> dict:
    """Run the sweeps of ``order`` on ``pool``, ``drivers`` sweeps at once, in that order.

    One sweep alone leaves the pool's cores idle while its last runs finish (and a sweep of
    one run uses one core), so ``drivers`` threads of this process each drive one sweep at
    a time. ``then(experiment)`` is called once the last of an experiment's sweeps has
    ended. Returns ``{key: wall seconds from its first sweep's start to its last's end}``.
    A stop signal (SIGINT, SIGTERM, SIGHUP) stops every sweep in flight: the threads end their
    sweeps as interrupted (resumable) before it is raised here.
    """
    seeds = {(e.key, name): seed for e, _ in order for name, seed in _sweeps(e)}

    def run(exp: Experiment, name: str):
        seed = seeds[exp.key, name]
        return _run_sweep(exp, name, seed, out, settings=settings, executor=pool, workers=None)

    driver = _SweepDriver(order, run, then, log)
    _in_threads(driver.drive, max(1, drivers))
    if driver.errors:
        raise driver.errors[0]
    return driver.times


def _in_threads(target: Callable[[], None], count: int) -> None:
    """Run ``target`` in ``count`` threads of this process until they all end.

    A stop signal is raised here once every thread has ended (the sweeps stop at their
    next look and write their manifests as interrupted).
    """
    threads = [
        threading.Thread(target=target, name=f"culture-sim-reproduce-{k}", daemon=True)
        for k in range(count)
    ]
    for t in threads:
        t.start()
    with stop_on_signals():
        try:
            for t in threads:
                while t.is_alive():
                    t.join(0.5)  # in short waits: a stop signal reaches this thread
        except KeyboardInterrupt:
            for t in threads:
                t.join()
            raise


class _SweepDriver:
    """What the threads of :func:`_drive_sweeps` share: the sweeps left, times and errors.

    Each thread runs :meth:`drive`; the first error stops every thread before its next sweep.
    """

    def __init__(self, order, run: Callable, then: Callable, log: Callable):
        self.todo = iter(order)
        self.run, self.then, self.log = run, then, log
        self.left = {e.key: len(_sweeps(e)) for e, _ in order}
        self.started: dict[str, float] = {}
        self.times: dict[str, float] = {}
        self.summaries: dict[str, object] = {}
        self.errors: list[BaseException] = []
        self.lock = threading.Lock()

    def drive(self) -> None:
        """Run sweeps one after the other until none is left or one failed."""
        while True:
            with self.lock:
                task = None if self.errors else next(self.todo, None)
                if task is None:
                    return
                exp, name = task
                self.started.setdefault(exp.key, time.monotonic())
            try:
                if self.ended(exp, name, self.run(exp, name)):
                    self.then(exp)
            except BaseException as exc:  # noqa: BLE001 - raised again in the calling thread
                with self.lock:
                    self.errors.append(exc)
                return

    def ended(self, exp: Experiment, name: str, summary) -> bool:
        """Count a sweep of ``exp`` done; whether it was the experiment's last (then logged)."""
        with self.lock:
            if name == exp.key:
                self.summaries[exp.key] = summary
            self.left[exp.key] -= 1
            if self.left[exp.key]:
                return False
            self.times[exp.key] = time.monotonic() - self.started[exp.key]
            _log_sweep(self.log, exp.key, self.summaries[exp.key], self.times[exp.key])
            return True


def analyse(key: str, tables: dict, fig_dir: Path, others: Sequence = ()) -> Claim:
    """The claim of experiment ``key`` measured from its tables (:mod:`.claims`).

    ``others``: ``(master seed, tables)`` of reruns under other master seeds (§7.1-7.3).
    """
    return analyse_claim(key, tables, fig_dir, others)


def analyse_experiment(key: str, out: Path, fig_dir: Path) -> Claim:
    """:func:`analyse` of experiment ``key`` from its folder ``out/<key>`` (and its reruns).

    A function of paths only, so that it can run in a worker process beside the runs.
    """
    others = [
        (seed, pf.read_tables(out / f"{key}-seed{seed}"))
        for seed in CHECK_SEEDS
        if (out / f"{key}-seed{seed}" / "exposures.csv").exists()
    ]
    return analyse(key, pf.read_tables(out / key), fig_dir, others)


def analyse_study(key: str, out: Path, fig_dir: Path) -> list[str]:
    """The report section of study ``key`` (``studies.STUDY_SECTIONS``) from ``out/<key>``.

    A function of paths only, like :func:`analyse_experiment`.
    """
    return STUDY_SECTIONS[key](out / key, fig_dir, out)


def _load_average() -> float | None:
    try:
        return os.getloadavg()[0]
    except (AttributeError, OSError):  # not on this system
        return None


def _done(value) -> cf.Future:
    fut: cf.Future = cf.Future()
    fut.set_result(value)
    return fut


def _engine_name(engine: str | None) -> str:
    """What ``engine`` means here (``auto``: the compiled engine; numba is a dependency)."""
    if engine in ("fast", "reference"):
        return engine
    return "fast (auto: the compiled engine)"


def reproduce(
    *,
    out: str | Path | None = None,
    quick: bool = False,
    docs: str | Path | None = None,
    workers: int | None = None,
    engine: str | None = None,
    only: Sequence[str] | None = None,
    analyse_only: bool = False,
    scenarios: str | Path | None = None,
) -> int:
    """Run the reproduction (``culture-sim reproduce``); return 0, or 1 when some runs failed.

    Args:
        out: Results folder (default ``reports/paper``, or ``reports/paper-quick`` if quick).
        quick: Reduced runs; the report goes to ``out/reproduction.md`` instead of ``docs/``.
        docs: Where the report and its figures go (default ``docs/``, or ``out`` if quick).
        workers: Worker processes (default: every core).
        engine: The model engine of every run (default: the scenarios', ``auto``).
        only: Experiment keys to run (default: all of :data:`EXPERIMENTS`).
        analyse_only: Reuse the tables already in ``out``.
        scenarios: Folder of the paper's scenarios (default ``scenarios/paper``).
    """
    out = Path(out or ("reports/paper-quick" if quick else "reports/paper"))
    docs = Path(docs) if docs else (out if quick else Path("docs"))
    report, fig_dir = docs / "reproduction.md", docs / "reproduction"
    exps = [e for e in EXPERIMENTS + STUDIES if only is None or e.key in only]
    workers = workers or os.cpu_count() or 1
    t0 = time.monotonic()
    load0 = _load_average()
    print(f"culture-sim reproduce: {len(exps)} experiments into {out}/")
    fig_dir.mkdir(parents=True, exist_ok=True)
    with process_pool(workers) if workers > 1 else contextlib.nullcontext() as pool:
        settings = _RunSettings(quick, engine, scenarios)
        times, analyses = _run_and_analyse(
            exps, out, fig_dir, pool, settings=settings, analyse_only=analyse_only, workers=workers
        )
        t_runs = time.monotonic() - t0
        claims, sections = _analysed(exps, analyses)
    times["analysis and figures after the last run"] = time.monotonic() - t0 - t_runs
    load = None if load0 is None else (load0, _load_average())
    run = Reproduction(
        quick, times, time.monotonic() - t0, workers, out, _engine_name(engine), load
    )
    write_report(claims, report, fig_dir, run, sections)
    print(f"culture-sim reproduce: report {report} ({time.monotonic() - t0:.0f} s)")
    return 1 if any(_has_failed_runs(out / e.key / "runs.csv") for e in exps) else 0


def _run_and_analyse(
    exps: Sequence[Experiment],
    out: Path,
    fig_dir: Path,
    pool: cf.Executor | None,
    *,
    settings: _RunSettings,
    analyse_only: bool,
    workers: int,
) -> tuple[dict, dict[str, cf.Future]]:
    """Run the experiments' sweeps; ``({key: wall seconds}, {key: its analysis})``.

    Each experiment's analysis goes to the pool as soon as its runs are done, so that it is
    drawn while the next experiments run (the analyses are independent). Without a pool,
    one experiment after the other in this process; ``analyse_only``: no runs.
    """
    analyses: dict[str, cf.Future] = {}

    def analyse_later(e: Experiment) -> None:
        step = analyse_study if e in STUDIES else analyse_experiment
        if pool is None:
            analyses[e.key] = _done(step(e.key, out, fig_dir))
        else:
            analyses[e.key] = pool.submit(step, e.key, out, fig_dir)

    times: dict = {}
    if analyse_only:
        for e in exps:
            analyse_later(e)
    elif pool is None:
        for e in exps:
            runs = run_experiments(
                [e],
                out,
                quick=settings.quick,
                engine=settings.engine,
                directory=settings.directory,
                workers=1,
            )
            times.update(runs)
            analyse_later(e)
    else:
        order = sweep_order(exps, quick=settings.quick, directory=settings.directory)
        times.update(
            _drive_sweeps(order, out, pool, analyse_later, settings=settings, drivers=workers)
        )
        times = {e.key: times[e.key] for e in exps}  # the report's order
    return times, analyses


def _analysed(exps: Sequence[Experiment], analyses: dict[str, cf.Future]) -> tuple[list, list]:
    """``(claims, sections)``: the experiments' claims and the studies' sections, in order."""
    claims, sections = [], []
    for e in exps:
        fut = analyses[e.key]
        if e in STUDIES:
            sections.append(fut.result())
            print(f"  {e.title}: section written")
            continue
        claims.append(fut.result())
        print(f"  {claims[-1].title}: {claims[-1].verdict}")
    return claims, sections


def _has_failed_runs(runs_csv: Path) -> bool:
    """Whether a ``runs.csv`` (when there is one) records a run whose status is not ok."""
    if not runs_csv.exists():
        return False
    with open(runs_csv, newline="") as fh:
        return any(row["status"] != "ok" for row in csv.DictReader(fh))
