"""The loop of a sweep: keep runs in flight, record each as it finishes, find the run that kills.

:func:`drive` feeds the run specifications lazily, at most :meth:`~.workers.Workers.capacity`
at a time, and hands every finished run's output to ``record``. Runs whose worker died are
run again *alone* (:meth:`~.workers.Workers.isolated`): at once on a local pool (which the
death broke), at the end on Dask. Only a run that kills its worker when alone is recorded as
failed; the runs that happened to share its pool or workers complete. On Dask the scheduler
is looked at every half second: when it has gone, the sweep stops with
:class:`~.errors.SchedulerLost` (the runs in flight are not recorded).
"""

from __future__ import annotations

import concurrent.futures as cf
import threading
from collections.abc import Callable, Iterable, Iterator

from .formatting import RunOutput
from .layout import TableLayout
from .signals import raise_if_stopped
from .workers import BROKEN, KILLED, LOST, Workers

__all__ = ["drive"]


def drive(
    workers: Workers,
    run_fn: Callable,
    layout: TableLayout,
    todo: Iterable,
    record: Callable[[RunOutput], None],
) -> None:
    """Run every specification of ``todo`` on ``workers`` and ``record`` each run's output.

    Raises:
        SchedulerLost: The Dask scheduler went away (the runs in flight are cancelled).
        RunInterrupted: A stop signal (the runs in flight are cancelled).
    """
    flight = _InFlight(workers, run_fn, layout, record)
    try:
        flight.run(iter(todo))
    except BaseException:
        workers.cancel(flight.pending)
        raise


class _InFlight:
    """The runs submitted and not yet recorded, and the steps of :func:`drive`."""

    def __init__(self, workers: Workers, run_fn, layout, record):
        self.workers, self.run_fn, self.layout, self.record = workers, run_fn, layout, record
        self.pending: dict[cf.Future, object] = {}
        self.later: list = []  # Dask's KilledWorker: rerun alone at the end
        self.in_thread = threading.current_thread() is not threading.main_thread()

    def run(self, todo: Iterator) -> None:
        upcoming = next(todo, None)
        while True:
            raise_if_stopped()
            self.workers.check_scheduler()
            upcoming = self._fill(upcoming, todo)
            if not self.pending:
                break
            finished = self._wait()
            self.workers.stop_overdue(self.pending)
            self._collect(finished)
        for spec in sorted(self.later, key=lambda s: s.run_id):
            self.record(self.workers.isolated(self.run_fn, spec, self.layout))

    def _fill(self, upcoming, todo: Iterator):
        """Submit runs until the workers' capacity; the next run not submitted yet."""
        while upcoming is not None and len(self.pending) < self.workers.capacity():
            self.pending[self.workers.submit(self.run_fn, upcoming, self.layout)] = upcoming
            upcoming = next(todo, None)
        return upcoming

    def _wait(self) -> set[cf.Future]:
        """The runs that finish first (none if the workers' look-again time passes)."""
        timeout = self.workers.wait_timeout()
        if self.in_thread:  # to see a stop signal the main thread caught (raise_if_stopped)
            timeout = 0.5 if timeout is None else min(timeout, 0.5)
        finished, _ = cf.wait(self.pending, timeout=timeout, return_when=cf.FIRST_COMPLETED)
        return finished

    def _collect(self, finished: set[cf.Future]) -> None:
        """Record the finished runs; keep aside those whose worker died or was lost."""
        suspects, lost = [], []
        for fut in finished:
            spec = self.pending.pop(fut)
            out = self.workers.outcome(fut, spec, self.layout)
            if out == BROKEN:
                suspects.append(spec)
            elif out == KILLED:
                self.later.append(spec)
            elif out == LOST:
                lost.append(spec)
            else:
                self.record(out)
        if lost:
            # the connection failed: if the scheduler is gone, it will show within seconds
            self.workers.check_scheduler(wait=10)
            self.later.extend(lost)  # it is there: a passing error; rerun them alone at the end
        if suspects:
            self._after_a_death(suspects)

    def _after_a_death(self, suspects: list) -> None:
        """A worker died: the pool is broken and every run still pending fails with it.

        Keep what finished, then run the others alone to find the one that kills.
        """
        workers = self.workers
        workers.worker_deaths += 1
        rest, _ = cf.wait(self.pending)
        for fut in rest:
            spec = self.pending.pop(fut)
            out = workers.outcome(fut, spec, self.layout)
            if isinstance(out, str):
                suspects.append(spec)
            else:
                self.record(out)
        workers.replace()
        for spec in sorted(suspects, key=lambda s: s.run_id):
            if spec.run_id in workers.timed_out:
                self.record(workers.timeout_failure(spec, self.layout))
            else:
                self.record(workers.isolated(self.run_fn, spec, self.layout))
