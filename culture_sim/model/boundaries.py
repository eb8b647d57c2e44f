"""Window boundaries: the old windows closed, the next ones opened.

At a tick where some agents' windows turn, :class:`Boundaries` closes the windows that ended
(the recorder takes them), restarts the arms that start outstretched, replaces the newcomers
of turnover, applies embodiment schedules, sets each arm's mode and chooses the models the
learners watch in their next window. The agents due at a tick are handled together when
nothing one of them changes is read by another (most ticks), else one after the other.
"""

from __future__ import annotations

import numpy as np

from ..engine import EXPLOIT, LEARN, SCRIPTED
from .attention import Attention, Turnover
from .population import Controls, Population
from .recorder import Recorder
from .schedule import Due, Stage
from .windows import OpenWindows

__all__ = ["Boundaries"]


class Boundaries:
    """Turns the windows of a stage at its events.

    Args:
        pop, ctl: The arms and the engine's arrays (modes, models, starts).
        attention: Chooses the learners' models; copies for ideal learners.
        recorder: Takes the closed windows.
        windows: The open windows' buffers (error sums restart at zero).
        renewal: Turnover, or ``None``.
    """

    def __init__(
        self,
        pop: Population,
        ctl: Controls,
        attention: Attention,
        recorder: Recorder,
        windows: OpenWindows,
        renewal: Turnover | None,
    ):
        self.pop, self.ctl, self.attention = pop, ctl, attention
        self.recorder, self.windows, self.renewal = recorder, windows, renewal

    def turn(self, t: int, stage: Stage, engine) -> None:
        """Window boundaries at tick ``t`` of ``stage``: close the old windows, open the next."""
        groups = stage.due_at(t, self.pop.T)
        if len(groups) == 1 and not groups[0].in_order:
            return self._turn_group(t, stage, groups[0], engine)
        if not groups:
            return
        parts = [g.idx for g in groups]
        due = np.sort(np.concatenate(parts)) if len(parts) > 1 else parts[0]
        if any(g.in_order for g in groups):
            # an embodiment change may be read by a later agent's window: keep the order
            return self._turn_in_order(t, stage, engine)
        # Nothing a window opening changes is read by another agent's window closing: close
        # them all (in agent order), then open them all, with the same draws in the same order.
        ctl, pop = self.ctl, self.pop
        e = (t - ctl.start[due]) // pop.T
        closing = (e > 0) & (e <= stage.windows[due])
        if closing.any():
            self._close(due[closing], e[closing] - 1, stage.mode[due[closing]], engine, t)
        if t >= stage.end:
            return
        scripted = stage.mode[due] == SCRIPTED
        if scripted.any():
            ctl.mode[due[scripted]] = SCRIPTED
            engine.reset(due[scripted])
        if scripted.all():
            return
        idx, e = due[~scripted], e[~scripted]
        if self.renewal is not None:
            self.renewal.replace_due(idx, e, engine)
        exploit = (
            (e == pop.exposures) if pop.protocol == "generational" else np.zeros(len(idx), bool)
        )
        reset = pop.sync[idx] | (e == 0) | exploit
        if reset.any():
            engine.reset(idx[reset])
        ctl.mode[idx] = np.where(exploit, EXPLOIT, LEARN)
        self._open(idx, self.attention.choose_models(idx), stage)

    def _turn_group(self, t: int, stage: Stage, g: Due, engine) -> None:
        """:meth:`turn` when one group of agents is due (they share the exposure)."""
        ctl, pop = self.ctl, self.pop
        e = (t - g.start) // pop.T
        if e > 0:
            closing = g.windows >= e
            if closing.all():
                self._close(g.idx, np.full(len(g.idx), e - 1), g.mode, engine, t)
            elif closing.any():
                idx = g.idx[closing]
                self._close(idx, np.full(len(idx), e - 1), g.mode[closing], engine, t)
        if t >= stage.end:
            return
        if g.scripted.size:
            ctl.mode[g.scripted] = SCRIPTED
            engine.reset(g.scripted)
        idx = g.learn
        if not idx.size:
            return
        if self.renewal is not None:
            self.renewal.replace_due(idx, np.full(len(idx), e), engine)
        exploit = pop.protocol == "generational" and e == pop.exposures
        if e == 0 or exploit:
            engine.reset(idx)
        elif g.sync.size:
            engine.reset(g.sync)
        ctl.mode[idx] = EXPLOIT if exploit else LEARN
        models = self.attention.choose_models(idx) if g.attend is None else g.attend
        self._open(idx, models, stage)

    def _turn_in_order(self, t: int, stage: Stage, engine) -> None:
        """:meth:`turn`, one agent after the other (embodiment changes)."""
        ctl, pop = self.ctl, self.pop
        T, E = pop.T, pop.exposures
        for i, (mode, start, windows) in stage.plan.items():
            if t < start or (t - start) % T:
                continue
            e = (t - start) // T
            one = np.array([i], dtype=np.int64)
            if 0 < e <= windows:
                self._close(one, np.array([e - 1]), np.array([mode]), engine, t)
            if t >= stage.end:
                continue
            if mode == SCRIPTED:
                ctl.mode[i] = SCRIPTED
                engine.reset([i])
                continue
            if self.renewal is not None:
                self.renewal.replace_due(one, np.array([e]), engine)
            exploit = pop.protocol == "generational" and e == E
            s = pop.specs[i]
            if s.schedule is not None:
                new = s.schedule.lengths_at(min(e, E - 1), s.lengths)
                if tuple(pop.lengths[i, : len(new)]) != tuple(new):
                    pop.lengths[i, : len(new)] = new
                    engine.set_lengths([i])
            if s.alice.synchronize or e == 0 or exploit:
                engine.reset([i])
            ctl.mode[i] = EXPLOIT if exploit else LEARN
            self._open(one, np.array([self.attention.choose_model(i)]), stage)

    def _close(self, idx: np.ndarray, es: np.ndarray, modes: np.ndarray, engine, t: int) -> None:
        """Close the windows of ``idx`` that ended with exposures ``es`` at tick ``t``."""
        self.recorder.close_windows(idx, es, modes, engine.library_counts(idx), t)

    def _open(self, idx: np.ndarray, models: np.ndarray, stage: Stage) -> None:
        """Open the learners' windows: the models they watch, no error yet, ideal copies."""
        self.ctl.attend[idx] = models
        self.windows.err[idx] = 0.0
        self.attention.copy_attended(idx, stage.plan)
