"""Many runs: sweeps over any executor (process pool, Dask), streaming CSV, resume."""

from .errors import BatchError, ResultsFolderError, ResultsWriteError, SchedulerLost
from .runner import BatchSummary, SerialExecutor, Sweep, run_scenario, sweep_of

__all__ = [
    "BatchError",
    "BatchSummary",
    "ResultsFolderError",
    "ResultsWriteError",
    "SchedulerLost",
    "SerialExecutor",
    "Sweep",
    "run_scenario",
    "sweep_of",
]
