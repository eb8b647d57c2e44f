"""The lock of a results folder, held while a sweep (or an analysis) writes it."""

from __future__ import annotations

import os
import platform
from collections.abc import Callable
from pathlib import Path

from .errors import ResultsFolderError
from .manifest import now
from .safe_io import open_existing

try:
    import fcntl
except ImportError:  # not POSIX (Windows): folders are not locked
    fcntl = None

__all__ = ["LOCK_NAME", "FolderLock"]

#: The lock file of a results folder (held while a sweep writes it; see :class:`FolderLock`).
LOCK_NAME = ".culture-sim.lock"


class FolderLock:
    """An exclusive lock on a results folder, held for the whole life of a run or resume.

    ``fcntl.flock`` on :data:`LOCK_NAME` inside the folder: released by the kernel when the
    holder ends, however it ends (a killed driver leaves no stale lock). The file records who
    holds it (process id, host, start time) so that a second writer can name the holder.
    Where ``fcntl`` does not exist (Windows) the folder is not locked.

    Args:
        path: The results folder (created, with its parents, if missing).
        wait: Wait for the holder to end instead of raising.
        waiting: Called with the holder's description before waiting.
        then: The end of the message when another process holds the lock.

    Raises:
        ResultsFolderError: Another process holds the lock (and not ``wait``).
    """

    def __init__(
        self,
        path: str | os.PathLike,
        wait: bool = False,
        waiting: Callable[[str], None] | None = None,
        then: str = "before resuming, or choose another --out folder",
    ):
        self.path = Path(path)
        self.created = not self.path.exists()
        self.path.mkdir(parents=True, exist_ok=True)
        self.file = self.path / LOCK_NAME
        self.made_file = not os.path.lexists(self.file)
        self._fh = open_existing(self.file, "r+")  # held until release(); never a link
        if fcntl is None:  # not POSIX: no lock
            return
        try:
            fcntl.flock(self._fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            self._fh.seek(0)
            holder = self._fh.read(200).strip() or "another process"  # what a holder wrote
            if not wait:
                self._fh.close()
                raise ResultsFolderError(
                    f"results folder {self.path} is being written by {holder}; wait for it "
                    f"to end (or stop it) {then}"
                ) from None
            if waiting is not None:
                waiting(holder)
            fcntl.flock(self._fh.fileno(), fcntl.LOCK_EX)
        self._fh.seek(0)
        self._fh.truncate()
        self._fh.write(f"culture-sim process {os.getpid()} on {platform.node()} since {now()}\n")
        self._fh.flush()

    def release(self, remove_folder: bool = False) -> None:
        """Release the lock; ``remove_folder``: also remove what we created (lock file, folder)."""
        if self._fh is None:
            return
        self._fh.close()
        self._fh = None
        if remove_folder and self.made_file:
            self.file.unlink(missing_ok=True)
        if remove_folder and self.created:
            try:
                self.path.rmdir()
            except OSError:
                pass
