"""Pausing Python's cyclic garbage collector while a run is built and simulated.

Building a population and running it allocate many long-lived objects (agents, graph
dicts, rows). Each allocation burst triggers the collector, which then walks every tracked
object of the process (modules, numba's and numpy's state included) and finds little to
free: a run owns its garbage until it ends, and reference counting frees the rest. At
10,000 arms that was about a tenth of a run's CPU time. :func:`paused_collection` turns
automatic collection off for the span of a run, and back on when the last overlapping span
ends (runs may execute in several threads of one process), whether it ends normally or by
an exception. A collector that was already off stays off.
"""

from __future__ import annotations

import gc
import threading
from collections.abc import Iterator
from contextlib import contextmanager

_lock = threading.Lock()
_paused = 0  # spans in progress
_restore = False  # whether the first span found the collector on


@contextmanager
def paused_collection() -> Iterator[None]:
    """Automatic cyclic collection off inside the ``with`` block, restored after.

    Overlapping blocks (threads) share one pause: the collector comes back on when the last
    of them ends, and only if it was on when the first began.
    """
    global _paused, _restore
    with _lock:
        if _paused == 0:
            _restore = gc.isenabled()
            gc.disable()
        _paused += 1
    try:
        yield
    finally:
        with _lock:
            _paused -= 1
            if _paused == 0 and _restore:
                gc.enable()
