"""``manifest.json``: the versions, the scenario (file hash and resolved content), executor, times.

:func:`write_manifest` writes it at the start of a sweep (``running``), when the sweep ends
(``complete`` or ``failed-runs``) or is stopped (``interrupted``); a resumed sweep keeps the
versions of each of its parts (:func:`manifest_parts`). :func:`read_manifest` and
:func:`incomplete` are how the readers of a folder tell whether it is finished.
"""

from __future__ import annotations

import datetime as _dt
import functools
import hashlib
import json
import math
import os
import platform
import sys
from collections.abc import Mapping, Sequence
from importlib import metadata
from pathlib import Path

from ..engine import resolve_engine
from ..version import __version__
from .safe_io import write_atomic

__all__ = [
    "MAX_MANIFEST_BYTES",
    "content_sha256",
    "incomplete",
    "manifest_parts",
    "now",
    "read_manifest",
    "version_changes",
    "versions",
    "write_manifest",
]

_DEPENDENCIES = (
    "mesa",
    "numpy",
    "networkx",
    "pandas",
    "scipy",
    "numba",
    "pyyaml",
    "pydantic",
    "seaborn",
    "matplotlib",
    "dask",
    "distributed",
)


@functools.cache  # installed versions do not change while a process writes its manifests
def _version(dist: str) -> str | None:
    try:
        return metadata.version(dist)
    except metadata.PackageNotFoundError:
        return None


def content_sha256(content) -> str:
    """sha256 of resolved scenario content, as canonical JSON."""
    text = json.dumps(content, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()


def now() -> str:
    """The current UTC time, ISO 8601 to the second."""
    return _dt.datetime.now(_dt.UTC).replace(microsecond=0).isoformat()


def versions() -> dict:
    """The versions this process runs: the package, Python and the dependencies."""
    return {
        "package": {"name": "culture-sim", "version": __version__},
        "python": sys.version.split()[0],
        "dependencies": {d: _version(d) for d in _DEPENDENCIES if _version(d)},
    }


def manifest_parts(old: Mapping | None) -> list[dict]:
    """The versions of each part of the sweep that ``old`` (a manifest) records.

    A manifest without ``parts`` counts as one part, with its top-level versions.
    """
    if not isinstance(old, Mapping):
        return []
    parts = old.get("parts")
    if isinstance(parts, list) and all(isinstance(p, dict) for p in parts):
        return list(parts)
    keys = ("package", "python", "dependencies")
    return [{"started": old.get("started"), **{k: old.get(k) for k in keys}}]


def version_changes(parts: Sequence[Mapping]) -> list[str]:
    """``name old -> new`` for each version that differs between the last part and now."""
    if not parts:
        return []
    last, mine = parts[-1], versions()

    def flat(v: Mapping) -> dict:
        package = v.get("package") if isinstance(v.get("package"), dict) else {}
        deps = v.get("dependencies") if isinstance(v.get("dependencies"), dict) else {}
        return {"culture-sim": package.get("version"), "python": v.get("python"), **deps}

    before, now_ = flat(last), flat(mine)
    return [
        f"{k} {before.get(k)} -> {now_.get(k)}"
        for k in sorted(set(before) | set(now_))
        if before.get(k) != now_.get(k)
    ]


#: Largest manifest read (it holds the resolved scenario; a scenario file is at most 5 MB).
MAX_MANIFEST_BYTES = 64 * 10**6


def read_manifest(path: str | os.PathLike) -> dict | None:
    """The manifest of a results folder, or ``None`` if it has none (or an unreadable one).

    At most :data:`MAX_MANIFEST_BYTES` are read; a manifest that is not a JSON object is
    unreadable, and a ``scenario`` (or its ``content``) that is not an object is left out.
    """
    f = Path(path) / "manifest.json"
    try:
        with open(f, "rb") as fh:
            data = fh.read(MAX_MANIFEST_BYTES + 1)
        manifest = json.loads(data) if len(data) <= MAX_MANIFEST_BYTES else None
    except (OSError, ValueError, RecursionError):
        return None
    if not isinstance(manifest, dict):
        return None
    scen = manifest.get("scenario")
    if not isinstance(scen, dict):
        manifest.pop("scenario", None)
    elif not isinstance(scen.get("content"), dict):
        scen.pop("content", None)
    return manifest


def incomplete(manifest: Mapping | None, recorded: int) -> str | None:
    """Why a folder holding ``recorded`` runs is not a finished sweep, or ``None`` if it is.

    Examples:
        >>> incomplete({"status": "interrupted", "runs": {"total": 8}}, 3)
        "incomplete: 3 of 8 runs recorded (manifest status 'interrupted')"
        >>> incomplete({"status": "complete", "runs": {"total": 3}}, 3) is None
        True
    """
    if not isinstance(manifest, Mapping):
        return "no readable manifest.json: whether every run is here cannot be told"
    status = manifest.get("status")
    runs = manifest.get("runs") if isinstance(manifest.get("runs"), Mapping) else {}
    total = runs.get("total")
    short = isinstance(total, int) and recorded < total
    if status in ("complete", "failed-runs") and not short:
        return None
    of = f"{recorded} of {total}" if isinstance(total, int) else f"{recorded}"
    return f"incomplete: {of} runs recorded (manifest status {status!r})"


def write_manifest(
    path: str | os.PathLike,
    *,
    scenario: Mapping,
    executor: Mapping,
    runs: Mapping,
    started: str,
    finished: str | None = None,
    resumed: Sequence[str] = (),
    status: str = "running",
    reason: str | None = None,
    earlier_parts: Sequence[Mapping] = (),
) -> Path:
    """Write ``manifest.json`` atomically and return its path.

    Args:
        path: The results folder.
        scenario: ``name``, ``path``, ``sha256`` (of the file), ``content_sha256`` and
            ``content`` (the resolved scenario).
        executor: What ran the runs (``kind``, ``workers``, ``address``...).
        runs: Counts (``total``, ``ok``, ``failed``).
        started: When the sweep first started.
        finished: When it ended (``None`` while running).
        resumed: When it was resumed.
        status: ``running``, ``complete``, ``failed-runs`` or ``interrupted``.
        reason: Why an interrupted sweep stopped (recorded only when given).
        earlier_parts: The versions of the earlier parts of a resumed sweep
            (:func:`manifest_parts`); this part's are added after them under ``parts``.
    """
    mine = versions()
    manifest = {
        **mine,
        "platform": platform.platform(),
        "scenario": dict(scenario),
        "engine": {**dict(executor), "model": _model_engine(scenario.get("content"))},
        "runs": dict(runs),
        "status": status,
        "started": started,
        "resumed": list(resumed),
        "finished": finished,
        "parts": [*earlier_parts, {"started": resumed[-1] if resumed else started, **mine}],
    }
    if reason is not None:
        manifest["reason"] = reason
    folder = Path(path)
    text = json.dumps(manifest, indent=2, sort_keys=False, default=_json_default) + "\n"
    return write_atomic(folder / "manifest.json", text, sync=False)


def _model_engine(content) -> dict | None:
    """The model engine the runs asked for and the one they ran on (CultureModel's rule)."""
    if not isinstance(content, Mapping):
        return None

    def generators(node):
        if isinstance(node, Mapping):
            for key, value in node.items():
                if key == "generator" and isinstance(value, str):
                    yield value
                else:
                    yield from generators(value)
        elif isinstance(node, list):
            for value in node:
                yield from generators(value)

    asked = content.get("engine", "auto")
    try:
        used = resolve_engine(asked, list(generators(content)))
    except ValueError:
        used = None
    return {"requested": asked, "used": used}


def _json_default(value):
    if isinstance(value, float) and not math.isfinite(value):
        return repr(value)
    if hasattr(value, "tolist"):
        return value.tolist()
    return str(value)
