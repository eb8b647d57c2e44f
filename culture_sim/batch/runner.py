"""Run every replicate of every sweep point of a scenario, on any executor, into a results folder.

Typical use::

    from culture_sim import run_scenario
    summary = run_scenario("scenarios/chain.yaml", "reports/chain")      # all local cores
    summary = run_scenario(path, out, workers=1)                         # serial, in-process
    summary = run_scenario(path, out, scheduler="tcp://10.0.0.5:8786")   # a Dask cluster
    print(summary.table()); raise SystemExit(summary.exit_code)

How a sweep goes (docs/results.md), and where each step is:

- The scenario becomes a :class:`~.plan.Sweep` of small picklable run specifications; the
  results folder is resolved, checked and locked (:mod:`.folder`, :mod:`.lock`,
  :mod:`.resume`) before anything is written.
- :func:`~.drive.drive` keeps at most :meth:`~.workers.Workers.capacity` runs in flight
  (twice the workers), fed lazily; each runs where the executor puts it and is formatted
  there (:mod:`.worker`), so the driver only appends text.
- Each finished run is appended and flushed at once (:class:`~.folder.ResultsFolder`); at the
  end the tables are put in ``run_id`` order and renamed into place. Any executor gives the
  same bytes (``wall_s`` aside): seeds belong to runs, and cells are formatted by value.
- A run that raises becomes a ``status=failed`` line of ``runs.csv``; the sweep goes on and
  :attr:`~.progress.BatchSummary.exit_code` is 1. A local worker process that dies breaks the
  process pool: the pool is replaced, and the runs that were in flight are run again one at a
  time, so that the one that kills its worker is found and recorded as failed while the
  others complete. On Dask the scheduler re-runs the tasks of a lost worker itself; when it
  gives up on a task (``KilledWorker`` after ``distributed.scheduler.allowed-failures``
  deaths, which may blame runs that merely shared the dying workers) the run is tried once
  more, alone, at the end of the sweep, and recorded as failed only if it still kills its
  worker (:mod:`.workers`).
- The default local pool has one worker process per core (at most one per run); a sweep of
  one run, or ``workers=1``, runs in this process. The workers fork from a server that has
  imported the model and loaded the compiled kernels once (:mod:`.executors`, :mod:`.warm`).
- ``resume=True`` completes an interrupted folder: runs with an ``ok`` line are kept, the rest
  (including failed runs) run again, and the files end as those of an uninterrupted sweep.
- SIGINT, SIGTERM and SIGHUP stop the sweep cleanly (:mod:`.signals`); the manifest
  (:mod:`.manifest`) then says ``interrupted`` and the folder is resumable.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import os
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from ..scenario.load import check_loaded, load_scenario
from .drive import drive
from .errors import SchedulerLost
from .folder import ResultsFolder, check_empty, resolve_results_folder, write_points, writing
from .formatting import RunOutput
from .frames import write_parquet
from .layout import TableLayout
from .lock import FolderLock
from .manifest import content_sha256, manifest_parts, now, version_changes, write_manifest
from .plan import Sweep, file_sha256, sweep_of
from .progress import BatchSummary, Progress
from .resume import finished_parquet, resumable
from .signals import stop_on_signals
from .workers import Execution, Workers

__all__ = ["run_scenario"]


def run_scenario(
    scenario,
    out_dir=None,
    executor: cf.Executor | None = None,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    scheduler_file: str | None = None,
    resume: bool = False,
    progress: bool | None = None,
    run_fn: Callable | None = None,
    overrides=None,
    max_in_flight: int | None = None,
    run_timeout: float | None = None,
    checked: bool = True,
) -> BatchSummary:
    """Run every replicate of every sweep point into the results folder: a :class:`BatchSummary`.

    Args:
        scenario: A scenario file, a loaded scenario (``load_scenario``) or a :class:`Sweep`.
        out_dir: The results folder (default ``reports/<scenario name>``): new or empty unless
            ``resume``, inside the folder it is named in.
        executor: Any ``concurrent.futures.Executor`` (the caller's: kept open); default a
            process pool over all cores, or in-process for ``workers=1`` or a single run.
        workers: Local worker processes (default: every core).
        scheduler: Address of a Dask scheduler (``tcp://host:8786``).
        scheduler_file: A Dask scheduler file, instead of ``scheduler``.
        resume: Complete an interrupted results folder.
        progress: Draw a progress bar on stderr (default: when stderr is a terminal).
        run_fn: Replace the scenario layer's ``execute_run``.
        overrides: ``--set`` overrides (``PATH=VALUE`` strings), when ``scenario`` is a file.
        max_in_flight: Runs submitted at once (default twice the workers).
        run_timeout: Seconds a run may take (local workers or Dask); a run still going then
            is stopped and recorded as failed, and the sweep goes on (default: no limit).
        checked: Whether the loaded ``scenario`` was checked (``load_scenario``'s ``check``);
            if not, it is checked here first (a file is loaded so; a :class:`Sweep`: unread).

    Raises:
        ScenarioError: A scenario not checked yet fails its check (nothing written).
        ResultsFolderError: ``out_dir`` escapes its parent, is not empty (without ``resume``),
            holds another sweep's results or another process writes it (nothing written).
        ResultsWriteError: The folder could not be written (disk full...).
        RunInterrupted: SIGINT, SIGTERM or SIGHUP stopped the sweep (the folder is resumable;
            its manifest says ``interrupted``).
        BatchError: The Dask scheduler cannot be reached or its workers differ.
    """
    t0 = time.monotonic()
    execution = Execution(executor, workers, scheduler, scheduler_file, max_in_flight, run_timeout)
    job = _job(_read_sweep(scenario, run_fn, overrides, checked), out_dir, resume, progress, t0)
    return _run(job, execution)


@dataclass
class _Job:
    """A sweep read and checked, and its results folder: what the steps of a sweep share."""

    sweep: Sweep
    out: Path
    layout: TableLayout
    digest: str  # content_sha256 of the resolved scenario (guards resume)
    resume: bool
    n_runs: int | None
    run_ids: list[int] | None  # the sweep's run ids, if its runs are a list
    progress: bool | None
    t0: float
    old: dict | None = None  # the manifest of the folder resumed


def _read_sweep(scenario, run_fn, overrides, checked: bool) -> Sweep:
    """The :class:`Sweep` of a scenario file, loaded scenario or sweep, checked once."""
    if isinstance(scenario, (str, os.PathLike)):
        scenario, overrides = load_scenario(str(scenario), list(overrides or []), check=False), None
        checked = False
    if not checked and not isinstance(scenario, Sweep):
        check_loaded(scenario)
    return sweep_of(scenario, run_fn, overrides)


def _job(sweep: Sweep, out_dir, resume: bool, progress, t0: float) -> _Job:
    """The sweep with its folder resolved and, on resume, checked to be this sweep's."""
    out = resolve_results_folder(out_dir, sweep.name)
    check_empty(out, resume)
    layout = sweep.layout()
    digest = content_sha256(sweep.content)
    if resume:
        resumable(out, digest, sweep.files, layout.tables())
    runs = sweep.runs
    n_runs = sweep.n_runs
    if n_runs is None and hasattr(runs, "__len__"):
        n_runs = len(runs)
    run_ids = [s.run_id for s in runs] if isinstance(runs, list | tuple) else None
    return _Job(sweep, out, layout, digest, resume, n_runs, run_ids, progress, t0)


def _run(job: _Job, execution: Execution) -> BatchSummary:
    """Start the workers, lock the folder, check it again and run (if anything is left)."""
    workers = Workers(execution, job.n_runs)
    try:
        with writing(job.out):
            lock = FolderLock(job.out)
    except BaseException:
        workers.close()
        raise
    try:
        # checked again now that no other process can write the folder
        check_empty(job.out, job.resume)
        if job.resume:
            job.old = resumable(job.out, job.digest, job.sweep.files, job.layout.tables())
        finished = finished_parquet(job.out, job.old, job.layout.tables()) if job.old else None
    except BaseException:
        workers.close()
        lock.release(remove_folder=True)
        raise
    if finished is not None:  # nothing to run: the folder is complete
        workers.close()
        lock.release()
        return _complete_already(job, finished, workers.info)
    with contextlib.ExitStack() as stack:
        stack.callback(lock.release)
        stack.enter_context(stop_on_signals())
        return _run_locked(job, workers)


def _complete_already(job: _Job, finished: dict[str, Path], info: dict) -> BatchSummary:
    """The summary of a folder resumed with nothing left to run."""
    runs_of = job.old.get("runs") if isinstance(job.old.get("runs"), dict) else {}
    total = int(runs_of.get("total") or 0)
    files = {**finished, "manifest": job.out / "manifest.json"}
    return BatchSummary(job.out, total, total, 0, total, time.monotonic() - job.t0, info, files)


class _Manifest:
    """What ``manifest.json`` records of the sweep throughout: written at each of its steps."""

    def __init__(self, job: _Job, executor: dict):
        sweep, old, out = job.sweep, job.old, job.out
        self.out = out
        self.fields = {
            "scenario": {
                "name": sweep.name,
                "path": sweep.source,
                "sha256": sweep.sha256 or file_sha256(sweep.source),
                "content_sha256": job.digest,
                "content": sweep.content,
                "files": dict(sweep.files),
            },
            "executor": executor,
            "started": old.get("started") if old and old.get("started") else now(),
            "resumed": list(old.get("resumed", [])) if old else [],
            "earlier_parts": manifest_parts(old),
        }
        if job.resume and (out / "runs.csv").exists():
            self.fields["resumed"].append(now())
        changed = version_changes(self.fields["earlier_parts"])
        if changed:
            print(
                f"culture-sim: note: {out} was written with other versions "
                f"({', '.join(changed)}); manifest.json keeps the versions of each part of "
                "the sweep",
                file=sys.stderr,
            )

    def write(self, runs: dict, **status) -> None:
        """Write the manifest with these counts of ``runs`` (and ``status``, ``reason``...)."""
        write_manifest(self.out, runs=runs, **self.fields, **status)


class _Tally:
    """The runs this call records: written to the folder, counted, shown on the progress line."""

    def __init__(self, job: _Job, folder: ResultsFolder, skipped: int):
        self.out, self.folder, self.skipped = job.out, folder, skipped
        show = sys.stderr.isatty() if job.progress is None else bool(job.progress)
        self.bar = Progress(job.n_runs, skipped, show)
        self.failed = 0
        self.failures: list[tuple[int, str]] = []  # the first ten
        self.written: list[int] = []  # run ids recorded by this call
        self.reason: str | None = None  # why the sweep stopped, when it was not a signal

    def record(self, result: RunOutput) -> None:
        """Append one finished run to the folder."""
        with writing(self.out):
            self.folder.write(result)
        self.written.append(result.run_id)
        self.bar.update(result.ok)
        if not result.ok:
            self.failed += 1
            if len(self.failures) < 10:
                self.failures.append((result.run_id, result.message))

    @property
    def done(self) -> int:
        """Runs in the folder: those kept from before and those recorded now."""
        return self.skipped + self.bar.done


def _run_locked(job: _Job, workers: Workers) -> BatchSummary:
    """The sweep proper, once the folder is locked and checked (see :func:`run_scenario`)."""
    folder = ResultsFolder(job.out, job.layout)
    manifest = _Manifest(job, workers.info)
    tally = None
    interrupted, opened = True, False
    try:
        with writing(job.out):
            done = folder.open(job.resume, job.run_ids)
            opened = True
            if job.sweep.points is not None:
                write_points(job.out, job.sweep.paths, job.sweep.points)
            tally = _Tally(job, folder, len(done))
            manifest.write({"total": job.n_runs})
        _drive_all(job, workers, tally, done)
        with writing(job.out):
            folder.finalize()
        interrupted = False
    finally:
        _shut_down(workers, folder, interrupted)
        if interrupted and opened:
            with contextlib.suppress(OSError):
                runs = {"total": job.n_runs, "done": tally.done if tally else 0}
                manifest.write(runs, status="interrupted", reason=tally.reason if tally else None)
    return _finish(job, workers, folder, manifest, tally)


def _drive_all(job: _Job, workers: Workers, tally: _Tally, done) -> None:
    """Run every run not ``done``; a lost scheduler says what was kept and how to resume."""
    todo = (s for s in job.sweep.runs if s.run_id not in done)
    try:
        drive(workers, job.sweep.run_fn, job.layout, todo, tally.record)
    except SchedulerLost as exc:
        tally.bar.close()
        tally.reason = str(exc)
        kept = sorted([*done, *tally.written])
        message = _lost_message(tally.reason, job.out, job.n_runs, kept, tally.failed)
        raise SchedulerLost(message) from None
    tally.bar.close()


def _shut_down(workers: Workers, folder: ResultsFolder, interrupted: bool) -> None:
    """Stop the workers (at once if interrupted) and close the tables, synced to the disk."""
    if interrupted:
        workers.abort()
    else:
        workers.close()
    with contextlib.suppress(OSError):
        folder.close()  # fsync: the tables are on the disk before the manifest says so


def _finish(job: _Job, workers: Workers, folder, manifest: _Manifest, tally) -> BatchSummary:
    """The final manifest, the Parquet tables if asked for, and the summary."""
    total = job.n_runs if job.n_runs is not None else tally.done
    ok = tally.done - tally.failed
    with writing(job.out):
        manifest.write(
            {"total": total, "ok": ok, "failed": tally.failed},
            finished=now(),
            status="failed-runs" if tally.failed else "complete",
        )
    files = {t: folder.file(t) for t in job.layout.tables()}
    if job.sweep.points is not None:
        files["points"] = job.out / "points.csv"
    if job.sweep.format == "parquet":
        files = {t: job.out / f"{t}.parquet" for t in files}
        with writing(job.out):
            write_parquet(job.out, list(files))
    files["manifest"] = job.out / "manifest.json"
    return BatchSummary(
        job.out,
        total,
        ok,
        tally.failed,
        tally.skipped,
        time.monotonic() - job.t0,
        workers.info,
        files,
        tally.failures,
        pool_replacements=workers.replaced,
        worker_deaths=workers.worker_deaths,
    )


def _lost_message(reason: str, out: Path, total, kept: list[int], failed: int) -> str:
    """What to tell the user when the scheduler went away (:class:`SchedulerLost`)."""
    of = f" of {total}" if total is not None else ""
    ids = f" (run ids {_ranges(kept)})" if kept else ""
    again = f"; {failed} of them failed and will run again" if failed else ""
    return (
        f"{reason} in the middle of the sweep; the runs in flight were lost with it. "
        f"{len(kept)}{of} runs finished and are kept in {out}{ids}{again}. To complete the "
        "folder, start the scheduler again (or use local workers) and run the same command "
        f"with --resume (the same scenario and --set values, --out {out})"
    )


def _ranges(ids: list[int], most: int = 8) -> str:
    """``0-4, 7, 9-12`` for sorted run ids; the first ``most`` ranges, then ``...``."""
    spans: list[list[int]] = []
    for i in ids:
        if spans and i == spans[-1][1] + 1:
            spans[-1][1] = i
        else:
            spans.append([i, i])
    text = [f"{a}-{b}" if b > a else str(a) for a, b in spans[:most]]
    return ", ".join(text + (["..."] if len(spans) > most else []))
