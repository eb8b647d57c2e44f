"""The errors of the batch layer, and how their messages quote what the user gave.

The command line maps each to its exit code (docs/results.md): :class:`ResultsFolderError`
2, :class:`ResultsWriteError` 3, :class:`SchedulerLost` 4, any other :class:`BatchError` 2.
"""

from __future__ import annotations

__all__ = [
    "BatchError",
    "ResultsFolderError",
    "ResultsWriteError",
    "SchedulerLost",
    "one_line",
    "shorten",
]


class BatchError(Exception):
    """A sweep that cannot start or go on (bad results folder, scheduler unreachable...)."""


class ResultsFolderError(BatchError):
    """The results folder cannot be used: not empty without ``resume``, or from another sweep.

    The command line reports it as an invalid command (exit code 2), with nothing written.
    """


class ResultsWriteError(BatchError):
    """The results folder could not be written (disk full, permissions...): names the path.

    The command line exits with code 3; what was written stays resumable.
    """


class SchedulerLost(BatchError):
    """The Dask scheduler went away in the middle of a sweep: names it and how to resume.

    The runs that had finished are kept (the manifest says ``interrupted``); the runs that
    were in flight are lost with the scheduler and run again by ``--resume``. The command
    line exits with code 4.
    """


def shorten(text, limit: int = 200) -> str:
    """``text`` quoted for a message, cut to ``limit`` characters (a 4 KB path is not echoed)."""
    text = repr(str(text))
    return text if len(text) <= limit else text[: limit - 4] + "...'"


def one_line(exc: BaseException) -> str:
    """``Type: message`` of an exception, as a failed run's ``message`` records it."""
    text = str(exc).strip()
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__
