"""What a sweep shows and tells: the progress line on stderr, and the :class:`BatchSummary`."""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["BatchSummary", "Progress"]


class Progress:
    """A one-line progress bar on stderr: runs done, failures, elapsed, ETA."""

    def __init__(self, total: int | None, skipped: int, enabled: bool, stream=None):
        self.total, self.skipped, self.enabled = total, skipped, enabled
        self.stream = stream or sys.stderr
        self.done = self.failed = 0
        self.t0 = time.monotonic()
        self._last = 0.0
        self._drawn = -1

    def update(self, ok: bool) -> None:
        """Count one more run done (``ok``: completed); redraw at most ten times a second."""
        self.done += 1
        self.failed += not ok
        if self.enabled and (time.monotonic() - self._last > 0.1 or self.done == self.total):
            self._draw()

    def _draw(self) -> None:
        self._last = time.monotonic()
        self._drawn = self.done
        elapsed = self._last - self.t0
        n = self.done + self.skipped
        if self.total:
            left = self.total - n
            eta = _clock(elapsed / self.done * left) if self.done else "?"
            width = 24
            fill = int(width * n / self.total) if self.total else width
            bar = f"[{'#' * fill}{'.' * (width - fill)}] {n}/{self.total} runs"
            tail = f" ETA {eta}"
        else:
            bar, tail = f"{n} runs", ""
        failed = f", {self.failed} failed" if self.failed else ""
        self.stream.write(f"\r{bar}{failed}, {_clock(elapsed)} elapsed{tail}   ")
        self.stream.flush()

    def close(self) -> None:
        """Draw the last state and end the line."""
        if self.enabled:
            if self._drawn != self.done:
                self._draw()
            self.stream.write("\n")
            self.stream.flush()


def _clock(seconds: float) -> str:
    s = int(round(seconds))
    return f"{s // 3600}:{s // 60 % 60:02d}:{s % 60:02d}"


@dataclass
class BatchSummary:
    """What a sweep did, for the caller and the command line.

    Attributes:
        out_dir: The results folder.
        total: Runs in the sweep.
        ok: Runs completed (including those kept from an earlier, resumed sweep).
        failed: Runs recorded as failed.
        skipped: Runs already done in the resumed folder (not run again).
        wall_s: Duration of this call.
        engine: What ran the runs (``kind``, ``workers``, ``address``).
        files: The tables and the manifest written.
        failures: ``(run_id, message)`` of the first failed runs.
        plot_error: Why the figures could not be drawn, if they could not.
        pool_replacements: Times a broken local process pool was replaced.
        worker_deaths: Worker deaths the runner saw (Dask's own retries not counted).
    """

    out_dir: Path
    total: int
    ok: int
    failed: int
    skipped: int
    wall_s: float
    engine: dict
    files: dict[str, Path]
    failures: list[tuple[int, str]] = field(default_factory=list)
    plot_error: str | None = None
    pool_replacements: int = 0
    worker_deaths: int = 0

    @property
    def exit_code(self) -> int:
        """0 when every run completed, 1 when some failed (docs/results.md, exit codes)."""
        return 1 if self.failed else 0

    def table(self) -> str:
        """A short text table of the sweep."""
        engine = self.engine.get("kind", "?")
        if engine == "serial":
            engine = "serial, in this process"
        elif self.engine.get("workers"):
            engine += f", {self.engine['workers']} workers"
        if self.engine.get("address"):
            engine += f" at {self.engine['address']}"
        rows = [
            (
                "runs",
                f"{self.total}"
                + (f" ({self.skipped} already done, resumed)" if self.skipped else ""),
            ),
            ("completed", str(self.ok)),
            ("failed", str(self.failed)),
            ("engine", engine),
            ("time", f"{self.wall_s:.1f} s"),
            ("results", str(self.out_dir)),
        ]
        rows += [(f"  {k}", v.name) for k, v in self.files.items()]
        if self.worker_deaths or self.pool_replacements:
            rows.append(
                (
                    "worker deaths",
                    f"{self.worker_deaths} (local pool replaced {self.pool_replacements} times)",
                )
            )
        width = max(len(k) for k, _ in rows)
        lines = [f"{k.ljust(width)}  {v}" for k, v in rows]
        for run_id, msg in self.failures:
            lines.append(f"failed run {run_id}: {msg[:200]}")
        if self.failed > len(self.failures):
            lines.append(
                f"... {self.failed - len(self.failures)} more failed runs "
                "(status=failed in runs.csv)"
            )
        if self.plot_error:
            lines.append(f"figures not drawn: {self.plot_error}")
        return "\n".join(lines)

    __str__ = table
