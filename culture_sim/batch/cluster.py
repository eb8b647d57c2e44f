"""Connecting to a Dask cluster: the scheduler's address, a bounded wait, the workers' version.

The runs of a sweep may go to a Dask scheduler (``--scheduler``, or the file
``dask scheduler --scheduler-file`` writes); every worker must run the same culture-sim
version as the driver, since the formatted rows travel (docs/cluster.md).
"""

from __future__ import annotations

import contextlib
import json
import logging
import os
import threading

from ..version import __version__
from .errors import BatchError, one_line, shorten
from .executors import DaskExecutor

__all__ = [
    "CONNECT_TIMEOUT",
    "MAX_SCHEDULER_FILE_BYTES",
    "connect",
    "connect_dask",
    "quiet",
    "restart_worker",
]


#: Seconds to wait for a Dask scheduler (``CULTURE_SIM_CONNECT_TIMEOUT`` changes it).
CONNECT_TIMEOUT = 30.0


def _connect_timeout() -> float:
    """``CULTURE_SIM_CONNECT_TIMEOUT`` (seconds, a finite number > 0), 30 s if unset."""
    text = os.environ.get("CULTURE_SIM_CONNECT_TIMEOUT")
    if not text:
        return CONNECT_TIMEOUT
    try:
        value = float(text)
    except ValueError:
        value = None
    if value is None or not 0 < value < 1e6:
        raise BatchError(
            "CULTURE_SIM_CONNECT_TIMEOUT: expected a number of seconds > 0 and below 10^6, "
            f"got {shorten(text)}"
        )
    return value


#: Largest scheduler file read (the file ``dask scheduler --scheduler-file`` writes is
#: a few hundred bytes).
MAX_SCHEDULER_FILE_BYTES = 64 * 1024
#: Longest scheduler address taken from a file.
_MAX_ADDRESS = 500


def _scheduler_address(scheduler_file: str) -> str:
    """The address in a Dask scheduler file; a missing or garbled file is an error at once.

    (``distributed`` itself waits for ever for a file that does not exist.) At most
    :data:`MAX_SCHEDULER_FILE_BYTES` are read, and nothing of the file is echoed.
    """
    name = shorten(scheduler_file)
    try:
        with open(scheduler_file, "rb") as fh:
            data = fh.read(MAX_SCHEDULER_FILE_BYTES + 1)
    except FileNotFoundError:
        raise BatchError(f"scheduler file {name}: no such file") from None
    except OSError as exc:
        raise BatchError(f"scheduler file {name}: cannot read it ({exc.strerror})") from None
    if len(data) > MAX_SCHEDULER_FILE_BYTES:
        raise BatchError(
            f"scheduler file {name}: expected the small JSON file written by dask scheduler "
            f"--scheduler-file, got more than {MAX_SCHEDULER_FILE_BYTES:,} bytes"
        )
    try:
        info = json.loads(data.decode("utf-8"))
    except (ValueError, RecursionError):
        raise BatchError(
            f"scheduler file {name}: expected the JSON file written by "
            "dask-scheduler --scheduler-file (with an address)"
        ) from None
    address = info.get("address") if isinstance(info, dict) else None
    if not isinstance(address, str) or not address or len(address) > _MAX_ADDRESS:
        raise BatchError(
            f"scheduler file {name}: expected a JSON object with an 'address' of at most "
            f"{_MAX_ADDRESS} characters (as written by dask-scheduler --scheduler-file)"
        )
    return address


def connect(scheduler: str | None, scheduler_file: str | None):
    """``(client, executor)`` of a Dask scheduler, its workers' version checked.

    Raises:
        BatchError: As :func:`connect_dask`.
    """
    try:
        import distributed  # the [dask] extra
    except ImportError as exc:
        raise BatchError(
            "running on a Dask cluster needs the 'distributed' package: "
            "pip install 'culture-sim[dask]'"
        ) from exc
    address = scheduler or _scheduler_address(scheduler_file)
    where = address if scheduler else f"{address} (from the scheduler file {scheduler_file})"
    limit = _connect_timeout()
    # distributed's own timeout does not cover every hang (a listener that never answers
    # the handshake): connect in a thread and give up after the limit
    outcome: dict = {}

    def attempt() -> None:
        try:
            outcome["client"] = distributed.Client(address, timeout=f"{limit}s")
        except BaseException as exc:  # noqa: BLE001 - reported below
            outcome["error"] = exc

    thread = threading.Thread(target=attempt, name="culture-sim-connect", daemon=True)
    thread.start()
    thread.join(limit + 5)
    if thread.is_alive():
        raise BatchError(
            f"cannot reach the Dask scheduler at {where}: no answer within {limit:g} s"
        )
    if "error" in outcome:
        raise BatchError(
            f"cannot reach the Dask scheduler at {where}: {one_line(outcome['error'])}"
        ) from None
    client = outcome["client"]
    try:
        _check_versions(client)
    except BaseException:
        client.close()
        raise
    return client, DaskExecutor(client.get_executor(pure=False))


def connect_dask(scheduler: str | None = None, scheduler_file: str | None = None):
    """A ``distributed.Client`` of the cluster sweeps run on, its workers' version checked.

    Raises:
        BatchError: No ``distributed``, an unreachable scheduler, or workers of another
            culture-sim version.
    """
    return connect(scheduler, scheduler_file)[0]


def _check_versions(client) -> None:
    """Every worker must run the same culture-sim version as this driver."""
    mine = _package_version()
    try:
        theirs = client.run(_package_version)
    except Exception as exc:  # noqa: BLE001 - a worker without culture_sim
        raise BatchError(
            f"a Dask worker cannot import culture_sim ({one_line(exc)}); install "
            f"culture-sim {mine} on every worker"
        ) from exc
    wrong = {w: v for w, v in theirs.items() if v != mine}
    if wrong:
        raise BatchError(
            f"Dask workers run another culture-sim version than this driver "
            f"({mine}): {wrong}; install the same version on every worker"
        )


def _package_version() -> str:
    return __version__


def restart_worker(client, worker: str) -> None:
    """Have the nanny of a Dask worker restart it (the thread of a stuck run cannot be stopped).

    A worker without a nanny cannot be restarted: its thread stays busy until the run ends.
    """
    with contextlib.suppress(Exception):
        client.restart_workers([worker], raise_for_error=False)


@contextlib.contextmanager
def quiet(*names: str, below: int = logging.CRITICAL + 1):
    """Silence the named loggers (their messages less severe than ``below``) for a while."""
    loggers = [logging.getLogger(n) for n in names]
    old = [lg.level for lg in loggers]
    for lg in loggers:
        lg.setLevel(below)
    try:
        yield
    finally:
        for lg, level in zip(loggers, old, strict=True):
            lg.setLevel(level)
