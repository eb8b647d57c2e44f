"""The exit codes of ``culture-sim`` and the error of an invalid command line.

0 success; 1 some runs failed (the others were written), or ``plot`` drew no figure; 2 the
scenario or the command line is invalid; 3 the results could not be written; 4 the Dask
scheduler went away mid-sweep; 128 + N stopped by signal N.
"""

EXIT_OK, EXIT_FAILED_RUNS, EXIT_INVALID, EXIT_WRITE, EXIT_LOST = 0, 1, 2, 3, 4


class CommandError(Exception):
    """An invalid command line or environment (exit code 2)."""
