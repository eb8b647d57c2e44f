"""Run every replicate of every sweep point of a scenario, on any executor, into a results folder.

Typical use::

    from culture_sim import run_scenario
    summary = run_scenario("scenarios/chain.yaml", "reports/chain")      # all local cores
    summary = run_scenario(path, out, workers=1)                         # serial, in-process
    summary = run_scenario(path, out, scheduler="tcp://10.0.0.5:8786")   # a Dask cluster
    print(summary.table()); raise SystemExit(summary.exit_code)

How a sweep goes (docs/results.md):

- The scenario layer expands the scenario into small picklable run specifications
  (``RunSpec``: run id, replicate, seed, swept values, resolved content);
  :func:`_execute_one` runs one where the executor puts it, and formats its rows there, so
  the driver only appends text.
- At most :attr:`_Engine.capacity` runs are in flight (twice the workers): the specifications
  are fed lazily, so the memory of the driver does not grow with the number of runs.
- Each finished run is appended and flushed at once (:class:`~.folder.ResultsFolder`); at the
  end the tables are put in ``run_id`` order and renamed into place. Any executor gives the
  same bytes (``wall_s`` aside): seeds belong to runs, and cells are formatted by value.
- A run that raises becomes a ``status=failed`` line of ``runs.csv``; the sweep goes on and
  :attr:`BatchSummary.exit_code` is 1. A local worker process that dies breaks the process
  pool: the pool is replaced, and the runs that were in flight are run again one at a time, so
  that the one that kills its worker is found and recorded as failed while the others complete.
  On Dask the scheduler re-runs the tasks of a lost worker itself; when it gives up on a task
  (``KilledWorker`` after ``distributed.scheduler.allowed-failures`` deaths, which may blame
  runs that merely shared the dying workers) the run is tried once more, alone, at the end of
  the sweep, and recorded as failed only if it still kills its worker.
- The default local pool has one worker process per core (at most one per run); a sweep of
  one run, or ``workers=1``, runs in this process. The workers fork from a server that has
  imported the model and loaded the compiled kernels once (:mod:`.warm`).
- ``resume=True`` completes an interrupted folder: runs with an ``ok`` line are kept, the rest
  (including failed runs) run again, and the files end as those of an uninterrupted sweep.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import hashlib
import json
import logging
import multiprocessing
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from pathlib import Path

from ..version import __version__
from .errors import (
    BatchError,
    ResultsFolderError,
    ResultsWriteError,
    SchedulerLost,
    one_line,
    shorten,
)
from .folder import ResultsFolder, check_empty, resolve_results_folder, write_points, writing
from .formatting import RunOutput, failed_run, format_run
from .frames import write_parquet
from .layout import TableLayout
from .lock import LOCK_NAME, FolderLock
from .manifest import content_sha256, manifest_parts, now, version_changes, write_manifest
from .repair import JOURNAL_NAME

__all__ = [
    "BatchError",
    "BatchSummary",
    "ResultsFolderError",
    "ResultsWriteError",
    "RunInterrupted",
    "SchedulerLost",
    "SerialExecutor",
    "Sweep",
    "connect_dask",
    "cores",
    "process_pool",
    "run_scenario",
    "sweep_of",
]


# --- what to run ----------------------------------------------------------------------------
@dataclass
class Sweep:
    """A sweep ready to run: the run specifications and how to execute one.

    :func:`sweep_of` builds one from a scenario; tests and programs may build their own.

    Attributes:
        name: The scenario's name (default results folder ``reports/<name>``).
        runs: Run specifications (``run_id``, ``replicate``, ``seed``, ``point``), any
            iterable; consumed lazily.
        run_fn: ``run_fn(spec) -> RunRecords``, a picklable top-level function.
        swept: The swept dotted paths (columns after ``point_id``), in sweep order.
        ticks: Whether ``ticks.csv`` is written.
        content: The resolved scenario (recorded in the manifest; its hash guards resume).
        source: The scenario file, if any.
        sha256: sha256 of the scenario file's bytes, if any.
        n_runs: Number of runs (for the progress bar), if known.
        exposure_columns: The model's per agent x exposure columns.
        files: ``{path: sha256}`` of every file the runs read (graph files): a resume
            refuses to continue when one of them has changed.
        points: ``(point_id, label, {path: value})`` of every point, for ``points.csv``
            (``None``: no points.csv).
        paths: Every swept or designed path (the columns of ``points.csv``).
        format: ``csv`` or ``parquet`` (the tables are converted at the end).
        texts: The short texts of the swept values that are mappings or lists
            (:attr:`TableLayout.texts`), written in their columns instead of the values.
    """

    name: str
    runs: Iterable
    run_fn: Callable
    swept: Sequence[str] = ()
    ticks: bool = False
    content: dict = field(default_factory=dict)
    source: str | None = None
    sha256: str | None = None
    n_runs: int | None = None
    exposure_columns: Sequence[str] | None = None
    files: dict[str, str] = field(default_factory=dict)
    points: Sequence | None = None
    paths: Sequence[str] = ()
    format: str = "csv"
    texts: dict[str, dict[str, str]] = field(default_factory=dict)

    def layout(self) -> TableLayout:
        """The columns of this sweep's tables."""
        cols = self.exposure_columns
        if cols is None:
            from ..model.model import EXPOSURE_COLUMNS as cols
        return TableLayout(tuple(self.swept), tuple(cols), bool(self.ticks), dict(self.texts))


def _dump(scenario) -> dict:
    if hasattr(scenario, "model_dump"):
        return scenario.model_dump(mode="json")
    if isinstance(scenario, dict):
        return dict(scenario)
    return dict(vars(scenario))


def sweep_of(scenario, run_fn: Callable | None = None, overrides=None) -> Sweep:
    """The :class:`Sweep` of a scenario file or loaded scenario (``load_scenario``)."""
    if isinstance(scenario, Sweep):
        if run_fn is not None:
            scenario.run_fn = run_fn
        return scenario
    from ..scenario.build import execute_run, expand_runs

    if isinstance(scenario, (str, os.PathLike)):
        from ..scenario.load import load_scenario

        scenario = load_scenario(str(scenario), list(overrides or []))
    runs = expand_runs(scenario)
    paths = list(runs[0].point) if runs else list(getattr(scenario, "sweep", None) or {})
    points, texts = _points_of(runs)
    output = getattr(scenario, "output", None)
    return Sweep(
        name=scenario.name,
        runs=runs,
        run_fn=run_fn or execute_run,
        swept=paths,
        texts={p: t for p, t in texts.items() if not all(_scalar(v.get(p)) for _, _, v in points)},
        ticks=bool(getattr(output, "ticks", False)),
        content=_dump(scenario),
        source=getattr(scenario, "source", None),
        sha256=getattr(scenario, "sha256", None),
        n_runs=len(runs),
        files=_referenced_files(runs),
        points=points,
        paths=paths,
        format=getattr(output, "format", "csv"),
    )


def _scalar(value) -> bool:
    return value is None or isinstance(value, (bool, int, float, str))


def _points_of(runs) -> tuple[list[tuple[int, str, dict]], dict[str, dict[str, str]]]:
    """``(point_id, label, point)`` of every point of the runs, and the values' short texts.

    The labels and texts are :func:`culture_sim.scenario.design.point_texts`'s.
    """
    from ..scenario.design import point_texts

    seen: dict[int, dict] = {}
    for spec in runs:
        seen.setdefault(spec.point_id, spec.point)
    ids = sorted(seen)
    texts = point_texts([seen[k] for k in ids], ids)
    points = [(k, label, seen[k]) for k, label in zip(ids, texts.labels, strict=True)]
    return points, texts.values


def _referenced_files(runs) -> dict[str, str]:
    """sha256 of every graph file the runs read (their paths are absolute after expansion)."""
    files: dict[str, str] = {}
    for spec in runs:
        graph = (spec.scenario or {}).get("graph") or {}
        path = graph.get("path") if graph.get("kind") == "file" else None
        if path and path not in files:
            files[path] = _file_sha256(path) or "missing"
    return files


# --- running one run (in a worker) ----------------------------------------------------------
#: In a local worker started with a run time limit: where it announces each run it starts.
_STARTS = None


def _execute_one(run_fn: Callable, spec, layout: TableLayout) -> RunOutput:
    """Run one specification and format its rows (executed by the workers)."""
    if _STARTS is not None:  # the driver times the run from now (``--run-timeout``)
        _STARTS.put((spec.run_id, os.getpid(), time.monotonic()))
    t0 = time.perf_counter()
    try:
        records = run_fn(spec)
        return format_run(spec, records, layout, time.perf_counter() - t0)
    except Exception as exc:  # the run failed: record it, the sweep goes on
        return failed_run(spec, layout, one_line(exc), time.perf_counter() - t0)


#: Topic of the Dask events by which workers announce the runs they start (``--run-timeout``).
START_TOPIC = "culture-sim-run-start"


def _execute_announced(run_fn: Callable, spec, layout: TableLayout) -> RunOutput:
    """:func:`_execute_one` on a Dask worker, which first tells the driver the run starts.

    The driver times the run from the event's arrival (its own clock): a run waiting in a
    worker's queue is not counted as running, nor is the one-time loading of the compiled
    kernels in a fresh worker process (:mod:`.warm`, imported first, as local workers do).
    """
    from distributed import get_worker

    from . import warm  # noqa: F401 - loads the kernels once per worker process

    worker = get_worker()
    worker.log_event(START_TOPIC, {"run_id": spec.run_id, "worker": worker.address})
    return _execute_one(run_fn, spec, layout)


def _worker_init(driver: int, starts) -> None:
    """Set up a local worker: leave signals to the driver, end when the driver is gone.

    SIGINT (a Ctrl+C reaches the whole process group) is ignored: the driver stops the
    workers itself. A worker whose driver died without stopping it (SIGKILL) exits within a
    second: on Linux the kernel kills it when its parent, the fork server, ends (which it
    does when the driver does); elsewhere, and as a second guard, a thread watches the
    driver's process id.
    """
    global _STARTS
    _STARTS = starts
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    parent = os.getppid()
    if sys.platform.startswith("linux"):
        with contextlib.suppress(Exception):
            import ctypes

            PR_SET_PDEATHSIG = 1
            ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGKILL)
            if os.getppid() != parent:  # the parent died before the call
                os._exit(1)

    def watch() -> None:
        while True:
            time.sleep(0.5)
            try:
                os.kill(driver, 0)
            except ProcessLookupError:
                os._exit(1)
            except PermissionError:  # the id now belongs to another user's process
                os._exit(1)
            if os.getppid() != parent:
                os._exit(1)

    threading.Thread(target=watch, name="culture-sim-parent-watch", daemon=True).start()


class RunInterrupted(KeyboardInterrupt):
    """The sweep was stopped by a signal (SIGINT, SIGTERM or SIGHUP); the folder is resumable.

    Attributes:
        signum: The signal's number (the command line exits with ``128 + signum``).
    """

    def __init__(self, signum: int):
        self.signum = signum
        super().__init__(f"interrupted by {signal.Signals(signum).name}")


#: Signals that stop a sweep cleanly.
STOP_SIGNALS = tuple(
    getattr(signal, name) for name in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, name)
)


class _StopRequest(threading.Event):
    """A stop signal caught in the main thread, for the sweeps other threads drive.

    Python runs signal handlers in the main thread only. ``culture-sim reproduce`` drives two
    sweeps at once from threads of its driver: their :func:`_drive` loops look at this every
    half second and stop the way the main thread's sweep stops, with :class:`RunInterrupted`.
    """

    signum = 0

    def raise_if_set(self) -> None:
        """Raise :class:`RunInterrupted` in a thread other than the main one, once set."""
        if self.is_set() and threading.current_thread() is not threading.main_thread():
            raise RunInterrupted(self.signum)


_STOP = _StopRequest()


@contextlib.contextmanager
def stop_on_signals():
    """Turn the stop signals into :class:`RunInterrupted` while a sweep runs.

    After the first one, further stop signals are ignored until the sweep has shut its
    workers down and written its manifest (so that the cleanup itself is not interrupted).
    Outside the main thread (where Python cannot set handlers) nothing is installed; the
    sweeps of such threads stop when the main thread has caught a signal (``_STOP``).
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = {s: signal.getsignal(s) for s in STOP_SIGNALS}
    _STOP.clear()

    def stop(signum, frame):
        for s in STOP_SIGNALS:
            signal.signal(s, signal.SIG_IGN)
        _STOP.signum = signum
        _STOP.set()
        raise RunInterrupted(signum)

    for s in STOP_SIGNALS:
        signal.signal(s, stop)
    try:
        yield
    finally:
        for s, handler in old.items():
            signal.signal(s, handler)


def _package_version() -> str:
    return __version__


# --- executors ------------------------------------------------------------------------------
class SerialExecutor(cf.Executor):
    """Runs each submitted call at once, in the calling process (``workers=1``)."""

    def submit(self, fn, /, *args, **kwargs) -> cf.Future:
        """Run ``fn(*args, **kwargs)`` now and return its completed future."""
        fut: cf.Future = cf.Future()
        try:
            fut.set_result(fn(*args, **kwargs))
        except BaseException as exc:  # noqa: BLE001 - handed to the caller through the future
            fut.set_exception(exc)
        return fut


class _DaskExecutor(cf.Executor):
    """A Dask ``ClientExecutor`` whose futures always complete.

    ``ClientExecutor`` (distributed 2026.11) forwards a task's outcome with a coroutine that
    dies, leaving the ``concurrent.futures`` future pending for ever, when the result of a
    finished task is lost with its worker and the task then fails with ``KilledWorker``. Here
    each Dask future hands its result or exception over from a done-callback instead. Tasks
    go through the same ``client.submit(fn, ..., pure=False)`` as the wrapped executor's.
    """

    def __init__(self, executor):
        self.inner = executor
        self.client = executor._client
        self.kwargs = dict(getattr(executor, "_kwargs", {}) or {"pure": False})

    def submit(self, fn, /, *args, **kwargs) -> cf.Future:
        """Submit ``fn(*args, **kwargs)`` to the cluster."""
        dask_future = self.client.submit(fn, *args, **{**self.kwargs, **kwargs})
        fut: cf.Future = cf.Future()
        # the only lasting reference to the Dask future, dropped once its outcome is handed
        # over, so that the cluster releases the result as soon as the runner has it
        task = [dask_future]

        def cancel_task(f: cf.Future) -> None:
            if f.cancelled() and task:
                # a client that lost its scheduler cannot send the cancellation (nor needs to)
                with contextlib.suppress(Exception):
                    task[0].cancel()

        fut.add_done_callback(cancel_task)
        dask_future.add_done_callback(lambda df: _hand_over(df, fut, task))
        return fut

    def shutdown(self, wait=True, *, cancel_futures=False) -> None:
        """Shut the wrapped executor down."""
        self.inner.shutdown(wait=wait)


def _hand_over(dask_future, fut: cf.Future, task: list) -> None:
    """Complete ``fut`` with the outcome of ``dask_future`` (runs in Dask's callback thread)."""
    if not fut.set_running_or_notify_cancel():
        task.clear()
        return  # cancelled by the runner
    try:
        result = dask_future.result()  # may wait while Dask recomputes a lost result
    except BaseException as exc:  # noqa: BLE001 - handed to the runner through the future
        fut.set_exception(exc)
    else:
        fut.set_result(result)
    finally:
        task.clear()


def cores() -> int:
    """The cores this process may run on: the default number of local workers."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


#: Outcomes of a run that did not report back (see :meth:`_Engine.outcome`).
BROKEN, KILLED, LOST = "broken-pool", "killed-worker", "connection-lost"


def process_pool(workers: int, starts=None) -> cf.ProcessPoolExecutor:
    """A local pool of ``workers`` processes as the runner makes them.

    Forked warm from the fork server (:func:`mp_context`), ending
    with the driver, leaving Ctrl+C to it (:func:`_worker_init`). ``starts``: the queue of
    ``--run-timeout``.
    """
    return cf.ProcessPoolExecutor(
        max_workers=workers,
        mp_context=mp_context(),
        initializer=_worker_init,
        initargs=(os.getpid(), starts),
    )


#: What the fork server imports before it forks a worker.
WARM_MODULE = "culture_sim.batch.warm"


def mp_context():
    """A fork server's context on POSIX (preloading :data:`WARM_MODULE`), else ``spawn``.

    Not the global default: importing Mesa sets it to ``spawn`` (each worker would import
    everything again), and ``fork`` copies whatever threads the driver has. Workers (and the
    replacements of a broken pool) fork from the server warm.
    """
    if "forkserver" not in multiprocessing.get_all_start_methods():
        return multiprocessing.get_context("spawn")
    ctx = multiprocessing.get_context("forkserver")
    ctx.set_forkserver_preload([WARM_MODULE])
    return ctx


class _Engine:
    """The executor of one sweep: submit runs, classify outcomes, replace a broken pool."""

    def __init__(
        self,
        executor=None,
        *,
        workers=None,
        scheduler=None,
        scheduler_file=None,
        n_runs=None,
        max_in_flight=None,
        run_timeout=None,
    ):
        self.client = None
        self.owned = executor is None
        self._stack = contextlib.ExitStack()  # undone by close()
        self.run_timeout = run_timeout
        self._starts = None
        self._max_in_flight = max_in_flight
        self._capacity_at = (0.0, 0)
        if executor is not None and (scheduler or scheduler_file):
            raise ValueError("give either an executor or a scheduler, not both")
        if executor is not None:
            self.executor = executor
            self.workers = getattr(executor, "_max_workers", None)
            self.info = {
                "kind": "custom",
                "class": f"{type(executor).__module__}.{type(executor).__qualname__}",
            }
            if isinstance(executor, cf.ProcessPoolExecutor):
                self.info["kind"] = "process-pool"
            if type(executor).__name__ == "ClientExecutor":
                self.executor = _DaskExecutor(executor)
                self.client = executor._client
                self.info = {"kind": "dask", "address": self.client.scheduler.address}
        elif scheduler or scheduler_file:
            self.client, self.executor = _dask(scheduler, scheduler_file)
            # a lost scheduler is reported by SchedulerLost; distributed would first log the
            # closed connection at INFO level, with a traceback
            self._stack.enter_context(_quiet("distributed.batched", below=logging.WARNING))
            self.workers = None
            self.info = {"kind": "dask", "address": self.client.scheduler.address}
        else:
            n = cores() if workers is None else int(workers)
            if n < 1:
                raise ValueError(f"workers must be >= 1, got {workers}")
            if n_runs is not None:
                n = max(1, min(n, n_runs))
            self.workers = n
            # a run can only be stopped from outside its process: a time limit needs a pool
            pool = n > 1 or run_timeout is not None
            if pool and run_timeout is not None:
                self._starts = mp_context().SimpleQueue()
            self.executor = self._new_pool() if pool else SerialExecutor()
            self.info = {"kind": "process-pool" if pool else "serial"}
        if run_timeout is not None and self._starts is None and self.client is None:
            raise BatchError(
                "--run-timeout needs local worker processes or a Dask cluster (not an "
                "executor given by the caller)"
            )
        if run_timeout is not None and self.client is not None:
            self.client.subscribe_topic(START_TOPIC, self._started_on_dask)
        if self.workers is not None:
            self.info["workers"] = self.workers
        self.replaced = 0
        self.worker_deaths = 0
        self.lost = False  # the Dask scheduler went away (see check_scheduler)
        self.started: dict[int, tuple[int, float]] = {}  # run_id -> (worker pid, start)
        self.timed_out: set[int] = set()

    def wait_timeout(self) -> float | None:
        """How long :func:`_drive` may wait for a run before looking again."""
        # overdue runs and a lost scheduler are looked for every half second
        return 0.5 if self.run_timeout is not None or self.client is not None else None

    def _new_pool(self) -> cf.ProcessPoolExecutor:
        return process_pool(self.workers, self._starts)

    def _started_on_dask(self, event) -> None:
        """A Dask worker started a run (:func:`_execute_announced`; in the client's thread)."""
        msg = event[1]
        self.started[msg["run_id"]] = (msg["worker"], time.monotonic())

    def stop_overdue(self, pending) -> None:
        """Stop every run in flight for longer than ``run_timeout`` seconds.

        Local workers: the run's worker is killed; the pool breaks, and :func:`_drive` then
        records these runs as failed (:meth:`timeout_failure`) and runs the others again.
        Dask: the run's future is cancelled (:meth:`outcome` then gives its failed line) and
        its worker restarted by its nanny, since a thread cannot be stopped from outside;
        Dask runs the worker's other tasks again elsewhere.
        """
        if self.run_timeout is None:
            return
        if self.client is not None:
            self._stop_overdue_on_dask(pending)
            return
        if self._starts is None:
            return
        while not self._starts.empty():
            run_id, pid, t = self._starts.get()
            self.started[run_id] = (pid, t)
        now_ = time.monotonic()
        for spec in pending.values():
            pid, t = self.started.get(spec.run_id, (None, None))
            if pid is not None and spec.run_id not in self.timed_out:
                if now_ - t > self.run_timeout:
                    self.timed_out.add(spec.run_id)
                    with contextlib.suppress(ProcessLookupError):
                        os.kill(pid, signal.SIGKILL)

    def _stop_overdue_on_dask(self, pending) -> None:
        now_ = time.monotonic()
        for fut, spec in list(pending.items()):
            worker, t = self.started.get(spec.run_id, (None, None))
            if worker is None or spec.run_id in self.timed_out or now_ - t <= self.run_timeout:
                continue
            self.timed_out.add(spec.run_id)
            fut.cancel()  # cancels the Dask task too (see _DaskExecutor.submit)
            # the other runs of that worker start again elsewhere, and announce it again
            for run_id, (w, _) in list(self.started.items()):
                if w == worker:
                    del self.started[run_id]
            threading.Thread(
                target=_restart_worker,
                args=(self.client, worker),
                name="culture-sim-restart-worker",
                daemon=True,
            ).start()

    def timeout_failure(self, spec, layout) -> RunOutput:
        """The ``runs.csv`` line of a run stopped by ``run_timeout``."""
        return failed_run(
            spec,
            layout,
            f"TimedOut: the run took longer than the run timeout ({self.run_timeout:g} s, "
            "--run-timeout) and its worker was stopped",
            None,
        )

    @property
    def serial(self) -> bool:
        return isinstance(self.executor, SerialExecutor)

    def capacity(self) -> int:
        """How many runs may be in flight now."""
        if self._max_in_flight:
            return self._max_in_flight
        if self.serial:
            return 1
        if self.client is not None:  # workers may join and leave: look again now and then
            t, cap = self._capacity_at
            if time.monotonic() - t > 5.0:
                try:
                    threads = sum(self.client.nthreads().values())
                except Exception:  # noqa: BLE001 - the scheduler is busy: keep the last value
                    threads = cap // 2
                cap = max(4, 2 * threads)
                self._capacity_at = (time.monotonic(), cap)
            return cap
        return 2 * (self.workers or cores())

    def submit(self, run_fn, spec, layout) -> cf.Future:
        announced = self.client is not None and self.run_timeout is not None
        try:
            return self.executor.submit(
                _execute_announced if announced else _execute_one, run_fn, spec, layout
            )
        except Exception:
            self.check_scheduler()
            raise

    def scheduler_gone(self) -> bool:
        """Whether the Dask client has lost its scheduler.

        The client then cancels every task in flight at once (``scheduler-connection-lost``)
        and tries to reconnect; a scheduler that comes back has forgotten them, so there is
        nothing to wait for.
        """
        return self.client is not None and self.client.status != "running"

    def check_scheduler(self, wait: float = 0.0) -> None:
        """Raise :class:`SchedulerLost` if the scheduler is gone, or goes within ``wait`` s."""
        if self.client is None:
            return
        deadline = time.monotonic() + wait
        while not self.scheduler_gone():
            if time.monotonic() >= deadline:
                return
            time.sleep(0.1)
        self.lost = True
        raise SchedulerLost(f"the Dask scheduler at {self.info.get('address')} was lost")

    def outcome(self, fut: cf.Future, spec, layout) -> RunOutput | str:
        """The run's output, or why there is none: :data:`BROKEN` or :data:`KILLED`.

        ``BROKEN``: a local worker died and broke the process pool (this run may be innocent).
        ``KILLED``: Dask gave up on the run after its workers died ``allowed-failures`` times
        (runs that shared those workers are blamed too). ``LOST``: the Dask client could not
        get the outcome (the task was cancelled or the connection failed): when the scheduler
        has gone, every run in flight ends so, and none of them is to be recorded.
        """
        if self.client is not None and self.run_timeout is not None:
            while not fut.done():  # a run alone (isolated): time it as in _drive
                cf.wait([fut], timeout=0.5)
                self.check_scheduler()
                self.stop_overdue({fut: spec})
            if spec.run_id in self.timed_out:
                return self.timeout_failure(spec, layout)
        try:
            if self.run_timeout is not None and self._starts is not None:
                try:  # a run alone (isolated): wait for it at most its time limit (+ start)
                    return fut.result(timeout=self.run_timeout + 30)
                except cf.TimeoutError:
                    self.timed_out.add(spec.run_id)
                    self.abort_workers()
                    return BROKEN
            return fut.result()
        except BrokenProcessPool:
            return BROKEN
        except Exception as exc:  # noqa: BLE001 - e.g. pickling errors: the run failed
            if type(exc).__name__ == "KilledWorker":
                return KILLED
            # the run's own errors come back as failed lines (_execute_one): these are Dask's
            if self.client is not None and isinstance(exc, (cf.CancelledError, OSError)):
                return LOST
            return failed_run(spec, layout, one_line(exc), None)

    def replace(self) -> None:
        """Put a new process pool in place of a broken one."""
        old = self.executor
        if not isinstance(old, cf.ProcessPoolExecutor):
            return
        old.shutdown(wait=True, cancel_futures=True)
        self.workers = self.workers or old._max_workers
        self.executor = self._new_pool()
        self.owned = True  # ours to shut down, even if the broken one was the caller's
        self.replaced += 1

    #: Tries of a run alone in a local pool before the deaths of its workers are blamed on it.
    ISOLATED_TRIES = 2

    def isolated(self, run_fn, spec, layout) -> RunOutput:
        """Run ``spec`` alone: if its workers still die, it is the run that kills them."""
        tries = self.ISOLATED_TRIES if isinstance(self.executor, cf.ProcessPoolExecutor) else 1
        for _ in range(tries):
            out = self.outcome(self.submit(run_fn, spec, layout), spec, layout)
            if out == LOST:
                self.check_scheduler(wait=10)
            if spec.run_id in self.timed_out:
                self.replace()
                return self.timeout_failure(spec, layout)
            if not isinstance(out, str):
                return out
            self.worker_deaths += 1
            self.replace()
        return failed_run(
            spec,
            layout,
            "WorkerDied: the worker process running this run died "
            "each time, also when it ran alone (killed, out of memory or "
            "exited)",
            None,
        )

    def cancel(self, futures) -> None:
        if self.lost:  # Dask has cancelled them already, and cannot be told
            return
        for f in futures:
            f.cancel()

    def abort_workers(self) -> None:
        """Stop the local worker processes now (their runs are lost; the pool breaks)."""
        ex = self.executor
        if not isinstance(ex, cf.ProcessPoolExecutor):
            return
        procs = list((getattr(ex, "_processes", None) or {}).values())
        for proc in procs:
            with contextlib.suppress(Exception):
                proc.kill()
        for proc in procs:
            with contextlib.suppress(Exception):
                proc.join(5)

    def abort(self) -> None:
        """Stop everything at once (an interrupted sweep): workers killed, tasks cancelled."""
        if self.owned and isinstance(self.executor, cf.ProcessPoolExecutor):
            self.abort_workers()
            with contextlib.suppress(Exception):
                self.executor.shutdown(wait=True, cancel_futures=True)
            return
        with contextlib.suppress(Exception):
            self.close()

    def close(self) -> None:
        with self._stack:
            self._close()

    def _close(self) -> None:
        if self.client is not None and self.run_timeout is not None and not self.lost:
            with contextlib.suppress(Exception):  # a caller's client keeps no handler of ours
                self.client.unsubscribe_topic(START_TOPIC)
        if self.owned and not self.serial:
            if self.client is not None:
                self.executor.shutdown(wait=False)
            else:
                self.executor.shutdown(wait=True, cancel_futures=True)
        if self.client is not None and self.owned:
            if not self.lost:
                self.client.close()
                return
            # the user gets SchedulerLost's message: not also the tracebacks distributed logs
            # when its reconnection attempts are cut short; nor wait for an answer that cannot
            # come (closing waits up to twice the connect timeout)
            with _quiet("distributed.client", "distributed.batched", "distributed.core"):
                self.client.close(timeout=5)


def _restart_worker(client, worker: str) -> None:
    """Have the nanny of a Dask worker restart it (the thread of a stuck run cannot be stopped).

    A worker without a nanny cannot be restarted: its thread stays busy until the run ends.
    """
    with contextlib.suppress(Exception):
        client.restart_workers([worker], raise_for_error=False)


@contextlib.contextmanager
def _quiet(*names: str, below: int = logging.CRITICAL + 1):
    """Silence the named loggers (their messages less severe than ``below``) for a while."""
    loggers = [logging.getLogger(n) for n in names]
    old = [lg.level for lg in loggers]
    for lg in loggers:
        lg.setLevel(below)
    try:
        yield
    finally:
        for lg, level in zip(loggers, old, strict=True):
            lg.setLevel(level)


#: Seconds to wait for a Dask scheduler (``CULTURE_SIM_CONNECT_TIMEOUT`` changes it).
CONNECT_TIMEOUT = 30.0


def _connect_timeout() -> float:
    """``CULTURE_SIM_CONNECT_TIMEOUT`` (seconds, a finite number > 0), 30 s if unset."""
    text = os.environ.get("CULTURE_SIM_CONNECT_TIMEOUT")
    if not text:
        return CONNECT_TIMEOUT
    try:
        value = float(text)
    except ValueError:
        value = None
    if value is None or not 0 < value < 1e6:
        raise BatchError(
            "CULTURE_SIM_CONNECT_TIMEOUT: expected a number of seconds > 0 and below 10^6, "
            f"got {shorten(text)}"
        )
    return value


#: Largest scheduler file read (the file ``dask scheduler --scheduler-file`` writes is
#: a few hundred bytes).
MAX_SCHEDULER_FILE_BYTES = 64 * 1024
#: Longest scheduler address taken from a file.
_MAX_ADDRESS = 500


def _scheduler_address(scheduler_file: str) -> str:
    """The address in a Dask scheduler file; a missing or garbled file is an error at once.

    (``distributed`` itself waits for ever for a file that does not exist.) At most
    :data:`MAX_SCHEDULER_FILE_BYTES` are read, and nothing of the file is echoed.
    """
    name = shorten(scheduler_file)
    try:
        with open(scheduler_file, "rb") as fh:
            data = fh.read(MAX_SCHEDULER_FILE_BYTES + 1)
    except FileNotFoundError:
        raise BatchError(f"scheduler file {name}: no such file") from None
    except OSError as exc:
        raise BatchError(f"scheduler file {name}: cannot read it ({exc.strerror})") from None
    if len(data) > MAX_SCHEDULER_FILE_BYTES:
        raise BatchError(
            f"scheduler file {name}: expected the small JSON file written by dask scheduler "
            f"--scheduler-file, got more than {MAX_SCHEDULER_FILE_BYTES:,} bytes"
        )
    try:
        info = json.loads(data.decode("utf-8"))
    except (ValueError, RecursionError):
        raise BatchError(
            f"scheduler file {name}: expected the JSON file written by "
            "dask-scheduler --scheduler-file (with an address)"
        ) from None
    address = info.get("address") if isinstance(info, dict) else None
    if not isinstance(address, str) or not address or len(address) > _MAX_ADDRESS:
        raise BatchError(
            f"scheduler file {name}: expected a JSON object with an 'address' of at most "
            f"{_MAX_ADDRESS} characters (as written by dask-scheduler --scheduler-file)"
        )
    return address


def _dask(scheduler: str | None, scheduler_file: str | None):
    try:
        import distributed
    except ImportError as exc:
        raise BatchError(
            "running on a Dask cluster needs the 'distributed' package: "
            "pip install 'culture-sim[dask]'"
        ) from exc
    address = scheduler or _scheduler_address(scheduler_file)
    where = address if scheduler else f"{address} (from the scheduler file {scheduler_file})"
    limit = _connect_timeout()
    # distributed's own timeout does not cover every hang (a listener that never answers
    # the handshake): connect in a thread and give up after the limit
    outcome: dict = {}

    def connect() -> None:
        try:
            outcome["client"] = distributed.Client(address, timeout=f"{limit}s")
        except BaseException as exc:  # noqa: BLE001 - reported below
            outcome["error"] = exc

    thread = threading.Thread(target=connect, name="culture-sim-connect", daemon=True)
    thread.start()
    thread.join(limit + 5)
    if thread.is_alive():
        raise BatchError(
            f"cannot reach the Dask scheduler at {where}: no answer within {limit:g} s"
        )
    if "error" in outcome:
        raise BatchError(
            f"cannot reach the Dask scheduler at {where}: {one_line(outcome['error'])}"
        ) from None
    client = outcome["client"]
    try:
        _check_versions(client)
    except BaseException:
        client.close()
        raise
    return client, _DaskExecutor(client.get_executor(pure=False))


def connect_dask(scheduler: str | None = None, scheduler_file: str | None = None):
    """A ``distributed.Client`` of the cluster sweeps run on, its workers' version checked.

    Raises:
        BatchError: No ``distributed``, an unreachable scheduler, or workers of another
            culture-sim version.
    """
    return _dask(scheduler, scheduler_file)[0]


def _check_versions(client) -> None:
    """Every worker must run the same culture-sim version as this driver."""
    mine = _package_version()
    try:
        theirs = client.run(_package_version)
    except Exception as exc:  # noqa: BLE001 - a worker without culture_sim
        raise BatchError(
            f"a Dask worker cannot import culture_sim ({one_line(exc)}); install "
            f"culture-sim {mine} on every worker"
        ) from exc
    wrong = {w: v for w, v in theirs.items() if v != mine}
    if wrong:
        raise BatchError(
            f"Dask workers run another culture-sim version than this driver "
            f"({mine}): {wrong}; install the same version on every worker"
        )


# --- progress and summary -------------------------------------------------------------------
class _Progress:
    """A one-line progress bar on stderr: runs done, failures, elapsed, ETA."""

    def __init__(self, total: int | None, skipped: int, enabled: bool, stream=None):
        self.total, self.skipped, self.enabled = total, skipped, enabled
        self.stream = stream or sys.stderr
        self.done = self.failed = 0
        self.t0 = time.monotonic()
        self._last = 0.0
        self._drawn = -1

    def update(self, ok: bool) -> None:
        self.done += 1
        self.failed += not ok
        if self.enabled and (time.monotonic() - self._last > 0.1 or self.done == self.total):
            self._draw()

    def _draw(self) -> None:
        self._last = time.monotonic()
        self._drawn = self.done
        elapsed = self._last - self.t0
        n = self.done + self.skipped
        if self.total:
            left = self.total - n
            eta = _clock(elapsed / self.done * left) if self.done else "?"
            width = 24
            fill = int(width * n / self.total) if self.total else width
            bar = f"[{'#' * fill}{'.' * (width - fill)}] {n}/{self.total} runs"
            tail = f" ETA {eta}"
        else:
            bar, tail = f"{n} runs", ""
        failed = f", {self.failed} failed" if self.failed else ""
        self.stream.write(f"\r{bar}{failed}, {_clock(elapsed)} elapsed{tail}   ")
        self.stream.flush()

    def close(self) -> None:
        if self.enabled:
            if self._drawn != self.done:
                self._draw()
            self.stream.write("\n")
            self.stream.flush()


def _clock(seconds: float) -> str:
    s = int(round(seconds))
    return f"{s // 3600}:{s // 60 % 60:02d}:{s % 60:02d}"


@dataclass
class BatchSummary:
    """What a sweep did, for the caller and the command line.

    Attributes:
        out_dir: The results folder.
        total: Runs in the sweep.
        ok: Runs completed (including those kept from an earlier, resumed sweep).
        failed: Runs recorded as failed.
        skipped: Runs already done in the resumed folder (not run again).
        wall_s: Duration of this call.
        engine: What ran the runs (``kind``, ``workers``, ``address``).
        files: The tables and the manifest written.
        failures: ``(run_id, message)`` of the first failed runs.
        plot_error: Why the figures could not be drawn, if they could not.
        pool_replacements: Times a broken local process pool was replaced.
        worker_deaths: Worker deaths the runner saw (Dask's own retries not counted).
    """

    out_dir: Path
    total: int
    ok: int
    failed: int
    skipped: int
    wall_s: float
    engine: dict
    files: dict[str, Path]
    failures: list[tuple[int, str]] = field(default_factory=list)
    plot_error: str | None = None
    pool_replacements: int = 0
    worker_deaths: int = 0

    @property
    def exit_code(self) -> int:
        """0 when every run completed, 1 when some failed (docs/results.md, exit codes)."""
        return 1 if self.failed else 0

    def table(self) -> str:
        """A short text table of the sweep."""
        engine = self.engine.get("kind", "?")
        if engine == "serial":
            engine = "serial, in this process"
        elif self.engine.get("workers"):
            engine += f", {self.engine['workers']} workers"
        if self.engine.get("address"):
            engine += f" at {self.engine['address']}"
        rows = [
            (
                "runs",
                f"{self.total}"
                + (f" ({self.skipped} already done, resumed)" if self.skipped else ""),
            ),
            ("completed", str(self.ok)),
            ("failed", str(self.failed)),
            ("engine", engine),
            ("time", f"{self.wall_s:.1f} s"),
            ("results", str(self.out_dir)),
        ]
        rows += [(f"  {k}", v.name) for k, v in self.files.items()]
        if self.worker_deaths or self.pool_replacements:
            rows.append(
                (
                    "worker deaths",
                    f"{self.worker_deaths} (local pool replaced {self.pool_replacements} times)",
                )
            )
        width = max(len(k) for k, _ in rows)
        lines = [f"{k.ljust(width)}  {v}" for k, v in rows]
        for run_id, msg in self.failures:
            lines.append(f"failed run {run_id}: {msg[:200]}")
        if self.failed > len(self.failures):
            lines.append(
                f"... {self.failed - len(self.failures)} more failed runs "
                "(status=failed in runs.csv)"
            )
        if self.plot_error:
            lines.append(f"figures not drawn: {self.plot_error}")
        return "\n".join(lines)

    __str__ = table


# --- the sweep ------------------------------------------------------------------------------
def _file_sha256(path: str | None) -> str | None:
    if not path or not Path(path).is_file():
        return None
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _holds_results(out: Path) -> bool:
    """Whether ``out`` holds any row of a run (not just headers, or half a header)."""
    journal = out / JOURNAL_NAME
    if journal.exists() and journal.stat().st_size > 0:
        return True
    for table in ("runs.csv", "exposures.csv", "ticks.csv"):
        with contextlib.suppress(OSError), open(out / table, "rb") as fh:
            fh.readline()
            if fh.readline():
                return True
    return False


def _own_entries(out: Path) -> list[str]:
    """The names in ``out`` that count as content: not the lock, not a stale temporary."""
    if not out.is_dir():
        return []
    return sorted(
        p.name
        for p in out.iterdir()
        if p.name != LOCK_NAME and not (p.name.startswith(".") and p.name.endswith(".tmp"))
    )


def _resumable(out: Path, digest: str, files: dict[str, str], tables=()) -> dict | None:
    """The manifest of a folder to resume, after checking it is this sweep's.

    ``None`` when the folder holds nothing yet (a resume then starts afresh). A folder that
    holds anything else must have a manifest written by this tool for this scenario: only
    the tables' headers of a sweep killed before its manifest was written may lack one.

    Raises:
        ResultsFolderError: Files without a readable manifest of this tool, of another
            scenario, or read from a file (graph file) that has changed since.
    """
    entries = _own_entries(out)
    if not entries:
        return None
    f = out / "manifest.json"
    headers_only = {f"{t}.csv" for t in tables} | {JOURNAL_NAME}
    if not f.exists() and set(entries) <= headers_only and not _holds_results(out):
        return None
    try:
        old = json.loads(f.read_text(encoding="utf-8"))
    except FileNotFoundError:
        old = None
    except (OSError, ValueError, RecursionError) as exc:
        raise ResultsFolderError(
            f"{f} is unreadable ({type(exc).__name__}), so nothing tells which scenario "
            f"the results in {out} are from: it cannot be resumed; choose another --out folder"
        ) from None
    package = old.get("package") if isinstance(old, dict) else None
    scen = old.get("scenario") if isinstance(old, dict) else None
    ours = isinstance(package, dict) and package.get("name") == "culture-sim"
    if not ours or not isinstance(scen, dict) or not isinstance(scen.get("content_sha256"), str):
        raise ResultsFolderError(
            f"{out} holds files ({', '.join(entries[:4])}{', ...' if len(entries) > 4 else ''}) "
            "without a manifest.json written by culture-sim that records the scenario's "
            "content_sha256, so nothing tells which scenario they are from: it cannot be "
            "resumed; choose another --out folder"
        )
    if scen["content_sha256"] != digest:
        raise ResultsFolderError(
            f"{out} holds the results of a different scenario (its resolved content differs "
            "from this one's); resume it with the same scenario and --set values, or choose "
            "another --out folder"
        )
    recorded = scen.get("files") if isinstance(scen.get("files"), dict) else {}
    for path, sha in files.items():
        if recorded.get(path) != sha:
            raise ResultsFolderError(
                f"the file {path}, which the scenario reads, has changed since the results "
                f"in {out} were written (its sha256 differs): resuming would mix two "
                "scenarios; restore the file or choose another --out folder"
            )
    return old


def _finished_parquet(out: Path, old: dict, tables) -> dict[str, Path] | None:
    """The tables of a finished sweep converted to Parquet, or ``None`` (not such a folder).

    Raises:
        ResultsFolderError: The Parquet sweep had failed runs: they cannot run again in place
            (the CSV tables they would be appended to are gone).
    """
    parquet = {t: out / f"{t}.parquet" for t in tables}
    if not parquet["runs"].is_file() or (out / "runs.csv").exists():
        return None
    if old.get("status") != "complete":
        raise ResultsFolderError(
            f"{out} holds a sweep whose tables were converted to Parquet with status "
            f"{old.get('status')!r}: its runs cannot be completed in place; run the scenario "
            "again in another --out folder"
        )
    return {t: f for t, f in parquet.items() if f.is_file()}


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
    """Run every replicate of every sweep point and write the results folder.

    Args:
        scenario: A scenario file, a loaded scenario (``load_scenario``) or a :class:`Sweep`.
        out_dir: The results folder (default ``reports/<scenario name>``). It must be missing
            or empty, unless ``resume``, and resolve inside the folder it is named in.
        executor: Any ``concurrent.futures.Executor`` (kept open: it is the caller's).
            Default: a process pool over all cores (see the module's doc), or in-process
            for ``workers=1`` or a single run.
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
        checked: Whether the loaded ``scenario`` was checked (``load_scenario``'s
            ``check``; a :class:`Sweep`: not read). If not, it is checked here first, as
            ``load_scenario`` would (a scenario file is loaded so).

    Returns:
        The :class:`BatchSummary`; its ``exit_code`` is 1 if some runs failed.

    Raises:
        ScenarioError: The check of a scenario not checked yet failed. Nothing is written.
        ResultsFolderError: ``out_dir`` escapes its parent, is not empty (without
            ``resume``), holds another sweep's results, or is being written by another
            process. Nothing is written.
        ResultsWriteError: The folder could not be written (disk full...).
        RunInterrupted: SIGINT, SIGTERM or SIGHUP stopped the sweep (the folder is
            resumable; its manifest says ``interrupted``).
        BatchError: The Dask scheduler cannot be reached or its workers differ.
    """
    t0 = time.monotonic()
    if run_timeout is not None and not run_timeout > 0:
        raise BatchError(f"--run-timeout: expected a number of seconds > 0, got {run_timeout}")
    if isinstance(scenario, (str, os.PathLike)):
        from ..scenario.load import load_scenario

        scenario, overrides = load_scenario(str(scenario), list(overrides or []), check=False), None
        checked = False
    if not checked and not isinstance(scenario, Sweep):
        from ..scenario.load import check_loaded

        check_loaded(scenario)
    sweep = sweep_of(scenario, run_fn, overrides)
    out = resolve_results_folder(out_dir, sweep.name)
    check_empty(out, resume)
    layout = sweep.layout()
    digest = content_sha256(sweep.content)
    if resume:
        _resumable(out, digest, sweep.files, layout.tables())
    runs = sweep.runs
    n_runs = (
        sweep.n_runs
        if sweep.n_runs is not None
        else (len(runs) if hasattr(runs, "__len__") else None)
    )
    run_ids = [s.run_id for s in runs] if isinstance(runs, list | tuple) else None
    return _run_engine(
        sweep,
        out,
        layout,
        digest,
        resume,
        runs,
        n_runs,
        run_ids,
        progress,
        t0,
        executor=executor,
        workers=workers,
        scheduler=scheduler,
        scheduler_file=scheduler_file,
        max_in_flight=max_in_flight,
        run_timeout=run_timeout,
    )


def _run_engine(
    sweep,
    out,
    layout,
    digest,
    resume,
    runs,
    n_runs,
    run_ids,
    progress,
    t0,
    *,
    executor,
    workers,
    scheduler,
    scheduler_file,
    max_in_flight,
    run_timeout,
) -> BatchSummary:
    """:func:`run_scenario` once the sweep is read: start the engine, lock the folder, run."""
    engine = _Engine(
        executor,
        workers=workers,
        scheduler=scheduler,
        scheduler_file=scheduler_file,
        n_runs=n_runs,
        max_in_flight=max_in_flight,
        run_timeout=run_timeout,
    )
    try:
        with writing(out):
            lock = FolderLock(out)
    except BaseException:
        engine.close()
        raise
    try:
        # checked again now that no other process can write the folder
        check_empty(out, resume)
        old = _resumable(out, digest, sweep.files, layout.tables()) if resume else None
        finished = _finished_parquet(out, old, layout.tables()) if old else None
    except BaseException:
        engine.close()
        lock.release(remove_folder=True)
        raise
    if finished is not None:  # nothing to run: the folder is complete
        engine.close()
        lock.release()
        runs_of = old.get("runs") if isinstance(old.get("runs"), dict) else {}
        total = int(runs_of.get("total") or 0)
        files = {**finished, "manifest": out / "manifest.json"}
        return BatchSummary(out, total, total, 0, total, time.monotonic() - t0, engine.info, files)
    with contextlib.ExitStack() as stack:
        stack.callback(lock.release)
        stack.enter_context(stop_on_signals())
        return _run_locked(
            sweep,
            out,
            layout,
            digest,
            old,
            engine,
            runs,
            n_runs,
            run_ids,
            resume,
            progress,
            t0,
        )


def _run_locked(
    sweep, out, layout, digest, old, engine, runs, n_runs, run_ids, resume, progress, t0
) -> BatchSummary:
    """The sweep proper, once the folder is locked and checked (see :func:`run_scenario`)."""
    folder = ResultsFolder(out, layout)
    scen_info = {
        "name": sweep.name,
        "path": sweep.source,
        "sha256": sweep.sha256 or _file_sha256(sweep.source),
        "content_sha256": digest,
        "content": sweep.content,
        "files": dict(sweep.files),
    }
    started = old.get("started") if old and old.get("started") else now()
    resumed = list(old.get("resumed", [])) if old else []
    if resume and (out / "runs.csv").exists():
        resumed.append(now())
    parts = manifest_parts(old)
    changed = version_changes(parts)
    if changed:
        print(
            f"culture-sim: note: {out} was written with other versions ({', '.join(changed)}); "
            "manifest.json keeps the versions of each part of the sweep",
            file=sys.stderr,
        )
    interrupted, opened = True, False
    n_failed = 0
    skipped = 0
    bar = None
    reason = None  # why an interrupted sweep stopped, when it was not a signal
    written: list[int] = []  # run ids recorded by this call
    try:
        with writing(out):
            done = folder.open(resume, run_ids)
            opened = True
            if sweep.points is not None:
                write_points(out, sweep.paths, sweep.points)
            skipped = len(done)
            show = sys.stderr.isatty() if progress is None else bool(progress)
            bar = _Progress(n_runs, skipped, show)
            write_manifest(
                out,
                scenario=scen_info,
                executor=engine.info,
                started=started,
                resumed=resumed,
                earlier_parts=parts,
                runs={"total": n_runs},
            )
        failures: list[tuple[int, str]] = []

        def record(result: RunOutput) -> None:
            nonlocal n_failed
            with writing(out):
                folder.write(result)
            written.append(result.run_id)
            bar.update(result.ok)
            if not result.ok:
                n_failed += 1
                if len(failures) < 10:
                    failures.append((result.run_id, result.message))

        todo = (s for s in runs if s.run_id not in done)
        try:
            _drive(engine, sweep.run_fn, layout, todo, record)
        except SchedulerLost as exc:
            bar.close()
            reason = str(exc)
            raise SchedulerLost(
                _lost_message(reason, out, n_runs, sorted([*done, *written]), n_failed)
            ) from None
        bar.close()
        with writing(out):
            folder.finalize()
        interrupted = False
    finally:
        if interrupted:
            engine.abort()
        else:
            engine.close()
        with contextlib.suppress(OSError):
            folder.close()  # fsync: the tables are on the disk before the manifest says so
        if interrupted and opened:
            with contextlib.suppress(OSError):
                write_manifest(
                    out,
                    scenario=scen_info,
                    executor=engine.info,
                    started=started,
                    resumed=resumed,
                    earlier_parts=parts,
                    runs={"total": n_runs, "done": skipped + (bar.done if bar else 0)},
                    status="interrupted",
                    reason=reason,
                )

    total = n_runs if n_runs is not None else skipped + bar.done
    ok = skipped + bar.done - n_failed
    with writing(out):
        write_manifest(
            out,
            scenario=scen_info,
            executor=engine.info,
            started=started,
            resumed=resumed,
            earlier_parts=parts,
            finished=now(),
            runs={"total": total, "ok": ok, "failed": n_failed},
            status="failed-runs" if n_failed else "complete",
        )
    files = {t: folder.file(t) for t in layout.tables()}
    if sweep.points is not None:
        files["points"] = out / "points.csv"
    if sweep.format == "parquet":
        files = {t: out / f"{t}.parquet" for t in files}
        with writing(out):
            write_parquet(out, list(files))
    files["manifest"] = out / "manifest.json"
    summary = BatchSummary(
        out,
        total,
        ok,
        n_failed,
        skipped,
        time.monotonic() - t0,
        engine.info,
        files,
        failures,
        pool_replacements=engine.replaced,
        worker_deaths=engine.worker_deaths,
    )
    return summary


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


def _drive(engine: _Engine, run_fn, layout, todo, record) -> None:
    """Keep ``engine.capacity()`` runs in flight until ``todo`` is exhausted.

    Runs whose worker died are run again *alone* (:meth:`_Engine.isolated`): at once on a
    local pool (which the death broke), at the end on Dask. Only a run that kills its worker
    when alone is recorded as failed; the runs that happened to share its pool or workers
    complete. On Dask, the scheduler is looked at every half second: when it has gone, the
    sweep stops with :class:`SchedulerLost` (the runs in flight are not recorded).
    """
    pending: dict[cf.Future, object] = {}
    todo = iter(todo)
    upcoming = next(todo, None)
    later = []  # Dask's KilledWorker: rerun alone at the end
    try:
        in_thread = threading.current_thread() is not threading.main_thread()
        while True:
            _STOP.raise_if_set()
            engine.check_scheduler()
            while upcoming is not None and len(pending) < engine.capacity():
                pending[engine.submit(run_fn, upcoming, layout)] = upcoming
                upcoming = next(todo, None)
            if not pending:
                break
            timeout = engine.wait_timeout()
            if in_thread:  # to see a stop signal the main thread caught (_STOP)
                timeout = 0.5 if timeout is None else min(timeout, 0.5)
            finished, _ = cf.wait(pending, timeout=timeout, return_when=cf.FIRST_COMPLETED)
            engine.stop_overdue(pending)
            suspects, lost = [], []
            for fut in finished:
                spec = pending.pop(fut)
                out = engine.outcome(fut, spec, layout)
                if out == BROKEN:
                    suspects.append(spec)
                elif out == KILLED:
                    later.append(spec)
                elif out == LOST:
                    lost.append(spec)
                else:
                    record(out)
            if lost:
                # the connection failed: if the scheduler is gone, it will show within seconds
                engine.check_scheduler(wait=10)
                later.extend(lost)  # it is there: a passing error; rerun them alone at the end
            if suspects:
                # A worker died: the pool is broken and every run still pending fails with it.
                # Keep what finished, then run the others alone to find the one that kills.
                engine.worker_deaths += 1
                rest, _ = cf.wait(pending)
                for fut in rest:
                    spec = pending.pop(fut)
                    out = engine.outcome(fut, spec, layout)
                    if isinstance(out, str):
                        suspects.append(spec)
                    else:
                        record(out)
                engine.replace()
                for spec in sorted(suspects, key=lambda s: s.run_id):
                    if spec.run_id in engine.timed_out:
                        record(engine.timeout_failure(spec, layout))
                    else:
                        record(engine.isolated(run_fn, spec, layout))
        for spec in sorted(later, key=lambda s: s.run_id):
            record(engine.isolated(run_fn, spec, layout))
    except BaseException:
        engine.cancel(pending)
        raise
