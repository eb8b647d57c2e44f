"""What runs in a worker: one run executed and formatted, and the set-up of a local worker.

:func:`execute_one` runs one specification where the executor puts it and formats its rows
there (:func:`~.formatting.format_run`), so that the driver only appends text; a run that
raises becomes its failed line. With a run time limit (``--run-timeout``) each worker first
announces the run it starts, so that the driver times it from then.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import signal
import sys
import threading
import time
from collections.abc import Callable

from .errors import one_line
from .formatting import RunOutput, failed_run, format_run
from .layout import TableLayout

__all__ = ["START_TOPIC", "execute_announced", "execute_one", "worker_init"]

#: In a local worker started with a run time limit: where it announces each run it starts.
_STARTS = None


def execute_one(run_fn: Callable, spec, layout: TableLayout) -> RunOutput:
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


def execute_announced(run_fn: Callable, spec, layout: TableLayout) -> RunOutput:
    """:func:`execute_one` on a Dask worker, which first tells the driver the run starts.

    The driver times the run from the event's arrival (its own clock): a run waiting in a
    worker's queue is not counted as running, nor is the one-time loading of the compiled
    kernels in a fresh worker process (:mod:`.warm`, imported first, as local workers do).
    """
    from distributed import get_worker  # the [dask] extra: on Dask workers only

    from . import warm  # noqa: F401 - here, in the worker: importing it loads the kernels

    worker = get_worker()
    worker.log_event(START_TOPIC, {"run_id": spec.run_id, "worker": worker.address})
    return execute_one(run_fn, spec, layout)


def worker_init(driver: int, starts) -> None:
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
