"""Many runs: sweeps over any executor (process pool, Dask), streaming CSV, resume.

:func:`run_scenario` runs a scenario's sweep into a results folder (docs/results.md); the
modules of the package are listed in docs/architecture.md.

The names below are loaded on first use, so that a module of the package that needs
none of the runner (``safe_io``, used by every command that writes) can be imported
without the model and Mesa.
"""

import importlib

#: Public name -> the module of this package that defines it.
_HOMES = {
    "BatchError": "errors",
    "BatchSummary": "progress",
    "ResultsFolderError": "errors",
    "ResultsWriteError": "errors",
    "RunInterrupted": "signals",
    "SchedulerLost": "errors",
    "SerialExecutor": "executors",
    "Sweep": "plan",
    "connect_dask": "cluster",
    "cores": "executors",
    "process_pool": "executors",
    "read_manifest": "manifest",
    "read_table": "frames",
    "run_scenario": "runner",
    "stop_on_signals": "signals",
    "sweep_of": "plan",
}

__all__ = sorted(_HOMES)


def __getattr__(name: str):
    if name in _HOMES:
        return getattr(importlib.import_module(f".{_HOMES[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_HOMES))
