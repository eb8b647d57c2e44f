"""The schedule of a run: stages, each agent's windows, the ticks at which windows turn.

A run is one or more *stages* (one in the concurrent protocol, one per generation in the
generational). A stage's plan gives each agent in it a mode (scripted or learning), the tick
its first window starts and how many windows it records; windows last ``T`` ticks, one after
the other. :class:`Schedule` lays out the stages and the rounds the DataCollector collects
at; :class:`Stage` is one stage's plan as arrays, with the agents grouped by start tick
(:class:`Due`), the ticks at which some window turns (``events``), and the span whose window
boundaries the engine may perform inside a block (:attr:`Stage.fused`, :meth:`crossings`).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..engine import LEARN, SCRIPTED, Bounds
from .collect import round_ticks
from .graph import lagged_depths
from .population import Population

__all__ = ["Due", "Schedule", "Stage", "plan_stages"]


def plan_stages(pop: Population, graph) -> list[tuple[int, int, dict]]:
    """The stages of the run: (first tick, ticks, {agent: (mode, start, windows)}).

    An imitator reading segments of k model actions starts k ticks after its model
    (granularity, alice/segments.py); with single actions the lag is 1 tick per level.
    """
    n, T, E = pop.n_agents, pop.T, pop.exposures
    specs, generation = pop.specs, pop.generation
    lag = [0 if s.is_demonstrator else s.alice.granularity.model for s in specs]
    stages = []
    if pop.protocol == "concurrent":
        start = lagged_depths(graph, pop.ids, pop.demonstrators, generation, lag)
        plan = {i: (SCRIPTED if specs[i].is_demonstrator else LEARN, start[i], E) for i in range(n)}
        return [(0, max(start) + E * T, plan)]
    t0 = 0
    for g in range(1, max(generation) + 1):
        plan, longest = {}, 1
        for i in range(n):
            if generation[i] == g - 1:
                plan[i] = (SCRIPTED, t0, E if g == 1 else 0)
            elif generation[i] == g:
                plan[i] = (LEARN, t0 + lag[i], E + 1)
                longest = max(longest, lag[i])
        stages.append((t0, longest + (E + 1) * T, plan))
        t0 += longest + (E + 1) * T
    return stages


class Schedule:
    """The stages of a run and its rounds (the DataCollector's collection points).

    Attributes:
        stages: ``(first tick, ticks, {agent: (mode, start, windows)})`` per stage.
        total_ticks: The run's length.
        rounds: ``(tick, stage, exposure)`` of each round (:func:`.collect.round_ticks`).
        round_at: ``{tick: round}``; ``round_ticks``: the rounds' ticks, in order.
    """

    def __init__(self, pop: Population, graph):
        self.stages = plan_stages(pop, graph)
        self.total_ticks = sum(s[1] for s in self.stages)
        self.rounds = round_ticks(self.stages, pop.T)
        self.round_at = {t: r for r, (t, _, _) in enumerate(self.rounds)}
        self.round_ticks = [t for t, _, _ in self.rounds]


class Due(NamedTuple):
    """Agents of a stage whose windows start at the same tick."""

    start: int
    idx: np.ndarray  # the agents, in order
    windows: np.ndarray  # windows each records
    mode: np.ndarray  # their modes in the plan
    scripted: np.ndarray  # those performing a script
    learn: np.ndarray  # those learning
    sync: np.ndarray  # learners reset at each window start
    attend: np.ndarray | None  # the models of the learners when no draw chooses them
    in_order: bool  # an embodiment schedule: one agent after the other


class Stage:
    """One stage's plan as arrays.

    Attributes:
        k, end, plan: The stage's number, its end tick, ``{agent: (mode, start, windows)}``.
        idx, windows, mode: The agents of the plan (in agent order), and per agent (all
            agents' rows) the windows it records and its mode.
        events, event_set: The ticks at which some window of the stage turns, and its end.
        groups: The agents by start tick (:class:`Due`).
        resets: Who restarts outstretched at a boundary after the first.
        fused: The ticks ``[from, until)`` whose boundaries the engine may perform, or ``None``.

    Args:
        k: The stage's number in ``stages``.
        stages: The run's stages.
        pop: The arms (``start``: each agent's first window tick, written here).
        start: The engine's array of first window ticks, set for the plan's agents.
        attention: Chooses the models of the groups that need no draw.
        in_kernel: Whether the engine may perform window boundaries at all.
    """

    def __init__(self, k: int, stages, pop: Population, start, attention, in_kernel: bool):
        t0, ticks, plan = stages[k]
        self.k, self.plan, self.end = k, plan, t0 + ticks
        n, T = pop.n_agents, pop.T
        for i, (_, s, _) in plan.items():
            start[i] = s
        self.events = sorted(
            {t for _, s, _ in plan.values() for t in range(s, self.end + 1, T)} | {self.end}
        )
        self.event_set = set(self.events)
        self.idx = np.fromiter(plan.keys(), dtype=np.int64, count=len(plan))
        self.windows = np.zeros(n, dtype=np.int64)
        self.mode = np.zeros(n, dtype=np.int64)
        for i, (mode, _, windows) in plan.items():
            self.windows[i] = windows
            self.mode[i] = mode
        by_start: dict[int, list[int]] = {}
        for i, (_, s, _) in plan.items():
            by_start.setdefault(s, []).append(i)
        self.groups = [
            self._group(s, np.array(v, dtype=np.int64), pop, attention) for s, v in by_start.items()
        ]
        self.resets = (self.mode == SCRIPTED) | pop.sync
        self.fused = self._fusable(pop, start) if in_kernel else None

    @property
    def n_rounds(self) -> int:
        """The most windows an agent of the stage records."""
        return max((w for _, _, w in self.plan.values()), default=0)

    def _group(self, start: int, due: np.ndarray, pop: Population, attention) -> Due:
        """What stays the same at every window boundary of the agents starting at ``start``."""
        mode = self.mode[due]
        learn = due[mode != SCRIPTED]
        off = attention.network.pred_off
        multi = bool((off[learn + 1] - off[learn] > 1).any())
        return Due(
            start=start,
            idx=due,
            windows=self.windows[due],
            mode=mode,
            scripted=due[mode == SCRIPTED],
            learn=learn,
            sync=learn[pop.sync[learn]],
            # no draw to make: the one model each watches
            attend=None
            if multi or attention.biased[learn].any()
            else attention.choose_models(learn),
            in_order=any(pop.specs[i].schedule is not None for i in due.tolist()),
        )

    def _fusable(self, pop: Population, start) -> tuple[int, int] | None:
        """The ticks ``[from, until)`` whose window boundaries the engine may perform.

        When every boundary after an agent's first window only closes the window, restarts
        the arm (scripts always, learners that synchronise) and reopens it with the same
        mode and model, nothing the model decides there depends on the run: the engine can
        perform those boundaries inside a block (:class:`~culture_sim.engine.Bounds`) and
        the model closes the windows from the block afterwards, the same numbers in the same
        order. That holds once every agent's first window is open, and in the generational
        protocol until the first demonstration (exploit) window opens. Not so with a draw of
        the model to watch: those stages keep one block per window (``None``). (Biased
        choices, turnover and embodiment changes never get here: ``in_kernel``.)
        """
        if not all(g.attend is not None and not g.in_order for g in self.groups):
            return None
        idx = self.idx
        until = self.end
        if pop.protocol == "generational":  # the demonstrations: a mode and a reset
            learn = idx[self.mode[idx] != SCRIPTED]
            until = int((start[learn] + pop.exposures * pop.T).min(initial=until))
        return int(start[idx].max(initial=0)), until

    def due_at(self, t: int, T: int) -> list[Due]:
        """The groups whose windows turn at tick ``t``."""
        return [g for g in self.groups if t >= g.start and (t - g.start) % T == 0]

    def crossings(self, t0: int, t1: int, start, T: int) -> tuple[Bounds, np.ndarray] | None:
        """The window boundaries of ticks ``t0 + 1 .. t1 - 1``, for the engine.

        With each one's exposure (the window it opens); ``None`` when there are none. By
        tick, then agent: the order in which the model handles them one at a time.
        """
        idx = self.idx
        starts = start[idx]
        lo = (t0 - starts) // T + 1  # the first boundary after t0 (every agent has started)
        count = np.maximum((t1 - 1 - starts) // T - lo + 1, 0)
        total = int(count.sum())
        if total == 0:
            return None
        agent = np.repeat(idx, count)
        first = np.cumsum(count) - count
        e = np.repeat(lo, count) + np.arange(total) - np.repeat(first, count)
        tick = start[agent] + e * T - t0
        order = np.lexsort((agent, tick))
        agent, e, tick = agent[order], e[order], tick[order]
        return Bounds(tick, agent, self.resets[agent]), e
