"""When a run has converged (the ``converged_tick`` column of ``runs.csv``, docs/measures.md).

:class:`ConvergenceDetector` follows the agents' action codes as a run goes (streaming, in
memory bounded by the longest period); :func:`converged_tick` is the same over a whole code
array.
"""

from __future__ import annotations

from collections.abc import Sequence

import numba
import numpy as np

__all__ = ["ConvergenceDetector", "converged_tick"]


class ConvergenceDetector:
    """Streaming ``converged_tick``: the first tick from which every agent is periodic.

    Agent ``i`` is *periodic with period p from tick s* up to tick ``t`` when
    ``x_i(u) = x_i(u - p)`` for every ``s + p <= u <= t``. The run has converged at ``c`` when
    every agent is periodic with some period ``p <= max_period`` from ``c`` (or earlier) for at
    least ``window`` ticks, i.e. through tick ``c + window - 1``; ``converged_tick`` is the first
    such ``c`` and stays ``None`` when that never happens.

    Feed blocks of consecutive ticks with :meth:`update` (one integer code per agent and tick,
    e.g. :func:`action_codes`). Per period it keeps the start of the current periodic stretch
    of each agent, so memory is ``O(max_period x agents)`` whatever the run length. Longer
    windows given in ``also`` are followed in the same pass: :attr:`ticks` maps each window
    length to its first tick (``stable_tick`` is the window of ``stable_for`` exposures).

    Examples:
        >>> d = ConvergenceDetector(n_agents=2, max_period=2, window=4)
        >>> d.update(0, np.array([[5, 1], [6, 2], [7, 1], [7, 2], [7, 1], [7, 2], [7, 1]]))
        >>> d.converged_tick
        2
    """

    def __init__(
        self, n_agents: int, max_period: int = 1, window: int = 72, also: Sequence[int] = ()
    ):
        if max_period < 1 or window < 1 or any(w < 1 for w in also):
            raise ValueError("max_period and window must be >= 1")
        self.n, self.P, self.window = int(n_agents), int(max_period), int(window)
        #: First tick of stability for each window length (``window`` and ``also``).
        self.ticks: dict[int, int | None] = dict.fromkeys(sorted({self.window, *map(int, also)}))
        self._hist = np.zeros((0, self.n), dtype=np.int64)  # last <= P codes, oldest first
        self._since = np.zeros((self.P, self.n), dtype=np.int64)
        self._t_first: int | None = None
        self._t_next: int | None = None
        self.converged_tick: int | None = None

    def update(self, t0: int, codes: np.ndarray) -> None:
        """Feed the codes of ticks ``t0 .. t0 + len(codes) - 1`` (shape ``(B, n_agents)``)."""
        if all(v is not None for v in self.ticks.values()) or self.n == 0:
            return  # (no agents: reshape(-1, 0) of an empty block would raise)
        codes = np.asarray(codes, dtype=np.int64).reshape(-1, self.n)
        B = len(codes)
        if B == 0:
            return
        if self._t_next is not None and t0 != self._t_next:
            raise ValueError(f"blocks must be consecutive: expected tick {self._t_next}, got {t0}")
        if self._t_first is None:
            self._t_first = t0
            self._windows = np.array(list(self.ticks), dtype=np.int64)
            self._found = np.full(len(self._windows), -1, dtype=np.int64)
        _convergence_nb(
            t0, codes, self._hist, self._since, self._t_first, self._windows, self._found
        )
        for w, found in zip(self._windows.tolist(), self._found.tolist(), strict=True):
            self.ticks[w] = None if found < 0 else found
        self.converged_tick = self.ticks[self.window]
        if B >= self.P:
            self._hist = codes[B - self.P :].copy()
        else:
            self._hist = np.concatenate([self._hist, codes])[-self.P :]
        self._t_next = t0 + B


@numba.njit(cache=True)
def _convergence_nb(t0, codes, hist, since, t_first, windows, found):  # pragma: no cover
    """One block of :meth:`ConvergenceDetector.update`, tick by tick.

    ``since[p - 1, a]``: where agent ``a``'s current ``p``-periodic stretch starts (updated
    in place); ``found[w]``: the first tick of window ``windows[w]`` (-1: not yet; set here).
    A stretch breaks at ``t`` when ``x(t) != x(t - p)``, and can start again at
    ``t - p + 1`` (never before ``t_first``); at a tick where no earlier tick ``t - p`` was
    seen, the relation counts as broken.
    """
    B, n = codes.shape
    h = hist.shape[0]
    P = since.shape[0]
    best = np.empty(n, dtype=np.int64)
    for k in range(B):
        t = t0 + k
        for a in range(n):
            x = codes[k, a]
            low = since[0, a]
            for p in range(1, P + 1):
                r = h + k - p  # row of tick t - p in hist + codes
                ok = False
                if r >= 0:
                    ok = x == (hist[r, a] if r < h else codes[r - h, a])
                if not ok:
                    start = max(t - p + 1, t_first)
                    if start > since[p - 1, a]:
                        since[p - 1, a] = start
                if p == 1 or since[p - 1, a] < low:
                    low = since[p - 1, a]
            best[a] = low
        for w in range(windows.shape[0]):
            if found[w] >= 0:
                continue
            done = True
            latest = best[0]
            for a in range(n):
                if t - best[a] + 1 < windows[w]:
                    done = False
                    break
                if best[a] > latest:
                    latest = best[a]
            if done:
                found[w] = latest


def converged_tick(
    codes: np.ndarray, max_period: int = 1, window: int = 72, t0: int = 0
) -> int | None:
    """Offline :class:`ConvergenceDetector` over a whole ``(ticks, agents)`` code array.

    Examples:
        >>> converged_tick(np.array([[1], [2], [3], [3], [3]]), window=3)
        2
        >>> converged_tick(np.array([[1], [2], [1], [2]]), max_period=1, window=3) is None
        True
    """
    codes = np.asarray(codes)
    d = ConvergenceDetector(codes.shape[1] if codes.ndim == 2 else 1, max_period, window)
    d.update(t0, codes)
    return d.converged_tick
