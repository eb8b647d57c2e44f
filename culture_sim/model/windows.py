"""The open exposure windows: the blocks the engine steps, folded into per-window buffers.

Each agent has at most one window open at a time. :class:`OpenWindows` holds, per agent,
the actions it performed and what it saw of its model at each tick of its window, the sums
of its errors, and streams every tick's actions into the convergence detector; with
``record_ticks`` it keeps the blocks for the per-tick table (:mod:`.ticks`).
"""

from __future__ import annotations

import numpy as np

from .. import measures
from ..engine import IDLE, Block, WindowBuffers
from .population import Population

__all__ = ["OpenWindows"]


class OpenWindows:
    """Per-agent buffers of the windows now open, filled block by block.

    Attributes:
        beh, seen: ``(n, T, n_max)`` each agent's actions and what it saw of its model,
            in degrees, in a narrow dtype (int8 when the step fits); ``None`` after the run.
        err: ``(n, 4)`` the window's error sums (total, action, state, effect).
        round_err: ``(rounds, 2)`` the imitators' error sums and counts per exposure of the
            stage (``mean_error``).
        convergence: The run's :class:`~culture_sim.measures.convergence.ConvergenceDetector`.
        ticks_chunks: ``(t0, active, live, block, starts)`` of each block, with
            ``record_ticks``.
    """

    def __init__(self, pop: Population, max_period: int, stable_for: int, record_ticks: bool):
        self.pop, self.record_ticks = pop, record_ticks
        T = pop.T
        self.convergence = measures.ConvergenceDetector(
            len(pop.imitators), max_period, T, also=(stable_for * T,)
        )
        self.ticks_chunks: list = []
        self.beh = self.seen = self.err = self.last_actions = self.round_err = None

    def open_stage(self, n_rounds: int) -> None:
        """Fresh buffers for a stage of ``n_rounds`` exposures."""
        pop = self.pop
        n, nmax, T = pop.n_agents, pop.n_max, pop.T
        # the open windows' actions in degrees (-step, 0 or step): int8 (int16 for a step
        # over 127) holds them in an eighth of int64's memory, most of a large population's
        # while it runs; read widened to int64
        small = np.int8 if pop.step <= np.iinfo(np.int8).max else np.int16
        self.beh = np.zeros((n, T, nmax), dtype=small)
        self.seen = np.zeros((n, T, nmax), dtype=small)
        self.err = np.zeros((n, 4))
        self.last_actions = np.zeros((n, nmax), dtype=np.int64)
        self.round_err = np.zeros((n_rounds, 2))

    def close_run(self) -> None:
        """No window opens again: the buffers go before the results are made."""
        self.beh = self.seen = None

    def fold(self, t0: int, block: Block, stage, ctl, engine, ending: int):
        """Fold a block's ticks into the open windows of ``stage`` (and the tick table).

        ``ending``: how many windows end inside the block (boundaries the engine performed;
        the compiled fold hands back their buffers). Returns those, or ``None``.
        """
        active = stage.idx[ctl.mode[stage.idx] != IDLE]
        if active.size == 0:
            return None
        fold = getattr(engine, "fold", None)
        if fold is None:
            self._fold_numpy(t0, block, active, stage, ctl)
            return None
        # the compiled engine folds the block in one pass, the same numbers
        buffers = WindowBuffers(self.beh, self.seen, self.err, self.last_actions)
        codes, ended = fold(t0, block, active, stage.windows, buffers, self.pop.imitators, ending)
        self.last_actions = block.actions[-1].copy()
        self.convergence.update(t0, codes)
        if self.record_ticks:
            self._keep_ticks(t0, block, active, stage, ctl.start)
        return ended

    def _live(self, t0: int, b: int, active, stage, start) -> tuple[np.ndarray, np.ndarray]:
        """``(B, A)``: whether tick ``t0 + k`` lies in a window of active agent ``a``; the ticks."""
        ticks = t0 + np.arange(b)
        start = start[active]
        windows = stage.windows[active]
        live = (ticks[:, None] >= start[None, :]) & (
            (ticks[:, None] - start[None, :]) // self.pop.T < windows[None, :]
        )
        return live, ticks

    def _keep_ticks(self, t0, block, active, stage, start) -> None:
        live, _ = self._live(t0, block.actions.shape[0], active, stage, start)
        self.ticks_chunks.append((t0, active, live, block, start[active].copy()))

    def _fold_numpy(self, t0: int, block: Block, active, stage, ctl) -> None:
        """:meth:`fold` in numpy (the reference engine's blocks)."""
        b = block.actions.shape[0]
        live, ticks = self._live(t0, b, active, stage, ctl.start)
        start = ctl.start[active]
        offset = (ticks[:, None] - start[None, :]) % self.pop.T  # (B, A)
        acts = block.actions[:, active]  # (B, A, nmax)
        prev = np.concatenate([self.last_actions[None], block.actions[:-1]])
        seen = prev[:, np.maximum(ctl.attend[active], 0)]
        rows = np.broadcast_to(active, offset.shape)
        self.beh[rows[live], offset[live]] = acts[live]
        self.seen[rows[live], offset[live]] = seen[live]
        err = np.where(np.isnan(block.errors[:, active]), 0.0, block.errors[:, active])
        err *= live[..., None]
        # tick by tick, so that a window's sum does not depend on how ticks fall into blocks
        acc = self.err[active]
        for k in range(b):
            acc += err[k]
        self.err[active] = acc
        self.last_actions = block.actions[-1].copy()
        codes = measures.action_codes(block.actions[:, self.pop.imitators], self.pop.step)
        self.convergence.update(t0, codes)
        if self.record_ticks:
            self.ticks_chunks.append((t0, active, live, block, start.copy()))
