"""Stopping a sweep cleanly: SIGINT, SIGTERM and SIGHUP become :class:`RunInterrupted`.

The sweep that catches one shuts its workers down, writes its manifest (``interrupted``) and
leaves a resumable folder; the command line exits with ``128 + signum``.
"""

from __future__ import annotations

import contextlib
import signal
import threading

__all__ = ["STOP_SIGNALS", "RunInterrupted", "raise_if_stopped", "stop_on_signals"]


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
    sweeps at once from threads of its driver: their :func:`~.drive.drive` loops look at this every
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


def raise_if_stopped() -> None:
    """Raise :class:`RunInterrupted` outside the main thread once it caught a stop signal."""
    _STOP.raise_if_set()
