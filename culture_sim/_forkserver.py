"""Where the worker processes come from: a warm fork server (standard library only).

The runner's pools fork their workers from one fork server that imported the model and
loaded its compiled kernels first (:mod:`culture_sim.batch.warm`). This module imports
nothing heavy, so that ``culture-sim reproduce`` can start that server before it imports the
runner and the scenarios, and the two warm up side by side.
"""

from __future__ import annotations

import multiprocessing
from collections.abc import Sequence

#: What the fork server imports before it forks a worker.
WARM_MODULE = "culture_sim.batch.warm"


def mp_context(preload: Sequence[str] = (WARM_MODULE,)):
    """A fork server's context on POSIX (preloading ``preload``), else fresh interpreters.

    Not the global default: importing Mesa sets it to ``spawn`` (each worker would import
    everything again), and ``fork`` copies whatever threads the driver has. Workers (and the
    replacements of a broken pool) fork from the server warm.
    """
    if "forkserver" not in multiprocessing.get_all_start_methods():
        return multiprocessing.get_context("spawn")
    ctx = multiprocessing.get_context("forkserver")
    ctx.set_forkserver_preload(list(preload))
    return ctx


def start() -> bool:
    """Start the fork server now, without waiting for it to warm up.

    Returns:
        Whether it is starting or running; ``False`` where there is no fork server or it
        could not be started this way (a pool then starts it itself).
    """
    if mp_context().get_start_method() != "forkserver":
        return False
    from multiprocessing import forkserver

    try:
        forkserver.ensure_running()
    except Exception:  # noqa: BLE001 - the pool starts it the usual way
        return False
    return True
