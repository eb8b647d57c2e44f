"""Files created in a results folder without following a link planted there.

A results folder may hold anything a user (or someone else) put in it: a symbolic link named
``.culture-sim.lock``, ``figures`` or ``.summary.csv.tmp`` would make a plain ``open`` write
through it, to a file outside the folder. Every writer of the package creates its files here:

- :func:`open_new`: a file created afresh (``O_CREAT | O_EXCL | O_NOFOLLOW``), after removing
  whatever entry had its name (a link is removed, never followed);
- :func:`open_existing`: a file appended to or locked (``O_NOFOLLOW``);
- :func:`write_atomic`: a whole file, written to a fresh hidden temporary beside it, synced,
  then renamed over the target (a rename replaces a link, it does not follow it);
- :func:`subfolder`: a folder such as ``figures/``, created if missing and checked to be a
  real folder (not a link) inside its parent.

A link in the way is refused with :class:`PlantedLinkError` (the command line exits 2).

Examples:
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> write_atomic(d / "a.txt", b"x").read_bytes()
    b'x'
"""

from __future__ import annotations

import contextlib
import errno
import io
import os
import stat
from collections.abc import Iterable
from pathlib import Path

__all__ = ["PlantedLinkError", "open_new", "open_existing", "write_atomic", "subfolder"]

_NOFOLLOW = getattr(os, "O_NOFOLLOW", 0)
_CLOEXEC = getattr(os, "O_CLOEXEC", 0)
_TMP_SUFFIX = ".tmp"


class PlantedLinkError(ValueError):
    """An entry of a results folder that the tool would write is a link or not a file.

    The command line reports it as an invalid results folder (exit code 2).
    """


def _refuse(path: Path, what: str) -> PlantedLinkError:
    return PlantedLinkError(
        f"{path} is {what}, not a file this tool wrote: a results folder's files are never "
        "written through links; remove it, or choose another --out folder"
    )


def _open(path: Path, flags: int, mode: str):
    try:
        fd = os.open(path, flags | _NOFOLLOW | _CLOEXEC, 0o666)
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            raise _refuse(path, "a symbolic link") from None
        raise
    if not stat.S_ISREG(os.fstat(fd).st_mode):
        os.close(fd)
        raise _refuse(path, "not a regular file")
    return os.fdopen(fd, mode)


def _remove_entry(path: Path) -> None:
    """Remove whatever has the name ``path`` (a file or a link; a folder is refused)."""
    try:
        info = os.lstat(path)
    except FileNotFoundError:
        return
    if stat.S_ISDIR(info.st_mode):
        raise _refuse(path, "a folder")
    os.unlink(path)


def open_new(path: str | os.PathLike, mode: str = "wb"):
    """Create ``path`` afresh for writing (an entry of that name is removed first, not followed).

    Args:
        path: The file.
        mode: ``wb`` or ``w`` (text, UTF-8).
    """
    path = Path(path)
    _remove_entry(path)
    fh = _open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, "wb")
    return fh if "b" in mode else _text(fh)


def _text(fh):
    return io.TextIOWrapper(fh, encoding="utf-8", newline="")


def open_existing(path: str | os.PathLike, mode: str = "ab"):
    """Open ``path`` to append (``ab``) or to read and write (``r+``), creating it if missing.

    A link at ``path`` is refused (:class:`PlantedLinkError`), never followed.
    """
    path = Path(path)
    if mode == "ab":
        return _open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, "ab")
    if mode == "r+":
        return _text(_open(path, os.O_RDWR | os.O_CREAT, "r+b"))
    raise ValueError(f"open_existing: mode 'ab' or 'r+', not {mode!r}")


def write_atomic(
    target: str | os.PathLike, data: bytes | str | Iterable[bytes], *, sync: bool = True
) -> Path:
    """Write ``target`` whole: a fresh hidden temporary beside it, synced, renamed over it.

    ``target`` is then either what it was or the whole new content; a link at ``target`` is
    replaced by the file, not written through.

    Args:
        target: The file.
        data: Its content: bytes, text (UTF-8), or chunks of bytes.
        sync: ``fsync`` the temporary before the rename.
    """
    target = Path(target)
    if target.is_dir() and not target.is_symlink():
        raise _refuse(target, "a folder")
    tmp = target.with_name(f".{target.name}{_TMP_SUFFIX}")
    if isinstance(data, str):
        data = data.encode()
    chunks = [data] if isinstance(data, bytes) else data
    try:
        with open_new(tmp) as out:
            for chunk in chunks:
                out.write(chunk)
            out.flush()
            if sync:
                os.fsync(out.fileno())
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    return target


def subfolder(parent: str | os.PathLike, name: str) -> Path:
    """``parent/name``, created if missing, refused if it is a link or not a folder."""
    path = Path(parent) / name
    with contextlib.suppress(FileExistsError):
        os.mkdir(path)
    info = os.lstat(path)
    if stat.S_ISLNK(info.st_mode):
        raise _refuse(path, "a symbolic link")
    if not stat.S_ISDIR(info.st_mode):
        raise _refuse(path, "not a folder")
    return path
