"""Many runs: sweeps over any executor (process pool, Dask), streaming CSV, resume.

:func:`run_scenario` runs a scenario's sweep into a results folder (docs/results.md); the
modules of the package are listed in docs/architecture.md.
"""

from .cluster import connect_dask
from .errors import BatchError, ResultsFolderError, ResultsWriteError, SchedulerLost
from .executors import SerialExecutor, cores, process_pool
from .frames import read_table
from .manifest import read_manifest
from .plan import Sweep, sweep_of
from .progress import BatchSummary
from .runner import run_scenario
from .signals import RunInterrupted, stop_on_signals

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
    "read_manifest",
    "read_table",
    "run_scenario",
    "stop_on_signals",
    "sweep_of",
]
