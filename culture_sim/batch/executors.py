"""The executors runs go to: in this process, a local process pool, a Dask cluster.

Any ``concurrent.futures.Executor`` runs a sweep. The default local pool
(:func:`process_pool`) has one worker process per core (:func:`cores`); its workers fork
warm from a server that has imported the model and loaded the compiled kernels once
(:func:`mp_context`, :mod:`.warm`). :class:`SerialExecutor` runs in this process
(``workers=1``); :class:`DaskExecutor` adapts a Dask ``ClientExecutor``.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import multiprocessing
import os

from .worker import worker_init

__all__ = ["WARM_MODULE", "DaskExecutor", "SerialExecutor", "cores", "mp_context", "process_pool"]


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


class DaskExecutor(cf.Executor):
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


def process_pool(workers: int, starts=None) -> cf.ProcessPoolExecutor:
    """A local pool of ``workers`` processes as the runner makes them.

    Forked warm from the fork server (:func:`mp_context`), ending with the driver, leaving
    Ctrl+C to it (:func:`~.worker.worker_init`). ``starts``: the queue of ``--run-timeout``.
    """
    return cf.ProcessPoolExecutor(
        max_workers=workers,
        mp_context=mp_context(),
        initializer=worker_init,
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
