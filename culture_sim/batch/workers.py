"""The workers of one sweep: submit runs, time them, classify outcomes, replace a broken pool.

:class:`Workers` wraps the executor a sweep runs on (:class:`Execution` says which): the
caller's, a Dask cluster's, a local process pool or this process. At most
:meth:`Workers.capacity` runs are in flight (twice the workers), so that the memory of the
driver does not grow with the number of runs. A run that did not report back has an outcome
of its own (:data:`BROKEN`, :data:`KILLED`, :data:`LOST`): a local worker process that dies
breaks the process pool, which is replaced, and a run that kills its worker each time it
runs alone is recorded as failed (:meth:`Workers.isolated`). A run over its time limit
(``run_timeout``) is stopped: its local worker is killed, or its Dask worker restarted.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import logging
import os
import signal
import threading
import time
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass

from .cluster import connect, quiet, restart_worker
from .errors import BatchError, SchedulerLost, one_line
from .executors import DaskExecutor, SerialExecutor, cores, mp_context, process_pool
from .formatting import RunOutput, failed_run
from .worker import START_TOPIC, execute_announced, execute_one

__all__ = ["BROKEN", "KILLED", "LOST", "Execution", "Workers"]

#: Outcomes of a run that did not report back (see :meth:`Workers.outcome`).
BROKEN, KILLED, LOST = "broken-pool", "killed-worker", "connection-lost"


@dataclass(frozen=True)
class Execution:
    """Where and how the runs of a sweep execute (the arguments of ``run_scenario``).

    Attributes:
        executor: The caller's ``concurrent.futures.Executor`` (kept open), if any.
        workers: Local worker processes (default: every core, at most one per run).
        scheduler: Address of a Dask scheduler.
        scheduler_file: A Dask scheduler file, instead of ``scheduler``.
        max_in_flight: Runs submitted at once (default twice the workers).
        run_timeout: Seconds a run may take (default: no limit).

    Raises:
        BatchError: ``run_timeout`` is not a number of seconds > 0.
    """

    executor: cf.Executor | None = None
    workers: int | None = None
    scheduler: str | None = None
    scheduler_file: str | None = None
    max_in_flight: int | None = None
    run_timeout: float | None = None

    def __post_init__(self):
        limit = self.run_timeout
        if limit is not None and not limit > 0:
            raise BatchError(f"--run-timeout: expected a number of seconds > 0, got {limit}")


class Workers:
    """The executor of one sweep: submit runs, classify outcomes, replace a broken pool.

    Args:
        execution: Which executor, how many runs in flight, the run time limit.
        n_runs: The runs of the sweep, if known (no more local workers than runs).

    Raises:
        ValueError: An executor and a scheduler both, or fewer than one worker.
        BatchError: The Dask scheduler cannot be reached or its workers differ, or a run
            time limit with the caller's executor.
    """

    def __init__(self, execution: Execution = Execution(), n_runs: int | None = None):
        self.client = None
        self.owned = execution.executor is None
        self._stack = contextlib.ExitStack()  # undone by close()
        self.run_timeout = execution.run_timeout
        self._starts = None
        self._max_in_flight = execution.max_in_flight
        self._capacity_at = (0.0, 0)
        if execution.executor is not None and (execution.scheduler or execution.scheduler_file):
            raise ValueError("give either an executor or a scheduler, not both")
        if execution.executor is not None:
            self._adopt(execution.executor)
        elif execution.scheduler or execution.scheduler_file:
            self._connect(execution.scheduler, execution.scheduler_file)
        else:
            self._start_local(execution.workers, n_runs)
        if self.run_timeout is not None and self._starts is None and self.client is None:
            raise BatchError(
                "--run-timeout needs local worker processes or a Dask cluster (not an "
                "executor given by the caller)"
            )
        if self.run_timeout is not None and self.client is not None:
            self.client.subscribe_topic(START_TOPIC, self._started_on_dask)
        if self.workers is not None:
            self.info["workers"] = self.workers
        self.replaced = 0
        self.worker_deaths = 0
        self.lost = False  # the Dask scheduler went away (see check_scheduler)
        self.started: dict[int, tuple[int, float]] = {}  # run_id -> (worker pid, start)
        self.timed_out: set[int] = set()

    def _adopt(self, executor: cf.Executor) -> None:
        """Run on the caller's executor (a Dask ``ClientExecutor``: through a DaskExecutor)."""
        self.executor = executor
        self.workers = getattr(executor, "_max_workers", None)
        self.info = {
            "kind": "custom",
            "class": f"{type(executor).__module__}.{type(executor).__qualname__}",
        }
        if isinstance(executor, cf.ProcessPoolExecutor):
            self.info["kind"] = "process-pool"
        if type(executor).__name__ == "ClientExecutor":
            self.executor = DaskExecutor(executor)
            self.client = executor._client
            self.info = {"kind": "dask", "address": self.client.scheduler.address}

    def _connect(self, scheduler: str | None, scheduler_file: str | None) -> None:
        """Run on the Dask cluster of ``scheduler`` (or of the scheduler file)."""
        self.client, self.executor = connect(scheduler, scheduler_file)
        # a lost scheduler is reported by SchedulerLost; distributed would first log the
        # closed connection at INFO level, with a traceback
        self._stack.enter_context(quiet("distributed.batched", below=logging.WARNING))
        self.workers = None
        self.info = {"kind": "dask", "address": self.client.scheduler.address}

    def _start_local(self, workers: int | None, n_runs: int | None) -> None:
        """Run on a local pool of ``workers`` processes, or in this process for one."""
        n = cores() if workers is None else int(workers)
        if n < 1:
            raise ValueError(f"workers must be >= 1, got {workers}")
        if n_runs is not None:
            n = max(1, min(n, n_runs))
        self.workers = n
        # a run can only be stopped from outside its process: a time limit needs a pool
        pool = n > 1 or self.run_timeout is not None
        if pool and self.run_timeout is not None:
            self._starts = mp_context().SimpleQueue()
        self.executor = self._new_pool() if pool else SerialExecutor()
        self.info = {"kind": "process-pool" if pool else "serial"}

    def wait_timeout(self) -> float | None:
        """How long :func:`~.drive.drive` may wait for a run before looking again."""
        # overdue runs and a lost scheduler are looked for every half second
        return 0.5 if self.run_timeout is not None or self.client is not None else None

    def _new_pool(self) -> cf.ProcessPoolExecutor:
        return process_pool(self.workers, self._starts)

    def _started_on_dask(self, event) -> None:
        """A Dask worker started a run (``execute_announced``; in the client's thread)."""
        msg = event[1]
        self.started[msg["run_id"]] = (msg["worker"], time.monotonic())

    def stop_overdue(self, pending) -> None:
        """Stop every run in flight for longer than ``run_timeout`` seconds.

        Local workers: the run's worker is killed; the pool breaks, and :func:`~.drive.drive` then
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
            fut.cancel()  # cancels the Dask task too (see DaskExecutor.submit)
            # the other runs of that worker start again elsewhere, and announce it again
            for run_id, (w, _) in list(self.started.items()):
                if w == worker:
                    del self.started[run_id]
            threading.Thread(
                target=restart_worker,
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
        """Whether the runs execute in this process."""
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
        """Submit one run (announced to the driver when Dask times it)."""
        announced = self.client is not None and self.run_timeout is not None
        try:
            return self.executor.submit(
                execute_announced if announced else execute_one, run_fn, spec, layout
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
            while not fut.done():  # a run alone (isolated): time it as drive() does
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
            # the run's own errors come back as failed lines (execute_one): these are Dask's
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
        """Cancel the runs in flight (not on a lost scheduler, which has cancelled them)."""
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
        """Shut down what this sweep started (a caller's executor stays open)."""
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
            with quiet("distributed.client", "distributed.batched", "distributed.core"):
                self.client.close(timeout=5)
