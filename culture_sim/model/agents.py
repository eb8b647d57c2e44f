"""Arm agents: demonstrators with a scripted behaviour, and ALICE imitators (§6, §8).

An :class:`AgentSpec` is plain data describing one arm (what a scenario file lists); the model
turns each into an :class:`ArmAgent`, the Mesa agent users inspect. The agents' numbers (pose,
library sizes) live in the model's engine, so that thousands of them step as arrays; the agent
is a view onto its row.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import mesa
import numpy as np

from ..alice.settings import AliceSettings

__all__ = ["AgentSpec", "ArmAgent", "EmbodimentSchedule"]


@dataclass(frozen=True)
class EmbodimentSchedule:
    """Segment lengths changing at exposure boundaries (§7.4; ALICE_SPEC §8).

    Either a rule (``every`` exposures add ``add`` to each segment, starting after
    ``start`` exposures, stopping at ``until``; ``add`` may be negative), optionally followed by a
    ``then`` rule once ``until`` is reached, or an explicit list of ``(exposure, lengths)``.

    Examples:
        >>> s = EmbodimentSchedule(every=2, add=1, until=(20, 20, 20))
        >>> [s.lengths_at(e, (10, 10, 10))[0] for e in (0, 1, 2, 3, 20, 25)]
        [10.0, 10.0, 11.0, 11.0, 20.0, 20.0]
    """

    every: int | None = None
    add: float = 0.0
    until: tuple[float, ...] | None = None
    start: int = 0
    then: EmbodimentSchedule | None = None
    changes: tuple[tuple[int, tuple[float, ...]], ...] = ()

    def lengths_at(self, exposure: int, initial: Sequence[float]) -> tuple[float, ...]:
        """Segment lengths during learning exposure ``exposure`` (0-based)."""
        current = np.asarray(initial, dtype=float)
        if self.changes:
            for k, lengths in sorted(self.changes):
                if k <= exposure:
                    current = np.asarray(lengths, dtype=float)
            return tuple(current.tolist())
        if not self.every or exposure < self.start:
            return tuple(current.tolist())
        steps = (exposure - self.start) // self.every
        if self.start > 0:  # the first change happens at `start`
            steps += 1
        if self.until is None:
            return tuple((current + steps * self.add).tolist())
        until = np.asarray(self.until, dtype=float)
        gap = until - current
        needed = int(np.max(np.ceil(np.abs(gap) / abs(self.add)))) if self.add else 0
        if steps < needed:
            return tuple((current + steps * self.add).tolist())
        if self.then is None:
            return tuple(until.tolist())
        reached = self.start + (needed - (1 if self.start > 0 else 0)) * self.every
        then = self.then
        then_start = reached + (then.start if then.start else then.every)
        shifted = EmbodimentSchedule(every=then.every, add=then.add, until=then.until,
                                     start=then_start, then=then.then)
        return shifted.lengths_at(exposure, until)


@dataclass(frozen=True)
class AgentSpec:
    """One arm of a population.

    Args:
        id: Unique name (a node of the observation graph).
        lengths: Segment lengths.
        behaviour: Scripted action sequence ``(T, n)`` for a demonstrator; ``None`` for an
            ALICE imitator.
        alice: The imitator's settings (ignored for demonstrators).
        schedule: Optional embodiment changes during learning.
    """

    id: str
    lengths: tuple[float, ...]
    behaviour: np.ndarray | None = None
    alice: AliceSettings = field(default_factory=AliceSettings)
    schedule: EmbodimentSchedule | None = None

    @property
    def is_demonstrator(self) -> bool:
        """Whether this arm performs a scripted behaviour."""
        return self.behaviour is not None


class ArmAgent(mesa.Agent):
    """A Rabit arm in the model: a demonstrator or an ALICE imitator.

    Attributes:
        spec: The arm's description.
        index: Its row in the engine's arrays.
        generation: Graph distance from the nearest demonstrator (``None`` if unreachable).
    """

    def __init__(self, model, spec: AgentSpec, index: int):
        super().__init__(model)
        self.spec = spec
        self.index = index
        self.generation: int | None = None

    @property
    def name(self) -> str:
        """The arm's id in the scenario."""
        return self.spec.id

    @property
    def role(self) -> str:
        """``demonstrator`` or ``imitator``."""
        return "demonstrator" if self.spec.is_demonstrator else "imitator"

    @property
    def lengths(self) -> np.ndarray:
        """Current segment lengths."""
        n = len(self.spec.lengths)
        return self.model.lengths[self.index, :n].copy()

    @property
    def state(self) -> np.ndarray:
        """Current joint angles (degrees)."""
        return self.model.engine.state_of(self.index)

    @property
    def library_size(self) -> tuple[int, int]:
        """``(keys, actions)`` in the correspondence library (zeros for demonstrators)."""
        keys, actions = self.model.engine.library_counts([self.index])
        return int(keys[0]), int(actions[0])

    def __repr__(self) -> str:
        return f"ArmAgent({self.name!r}, {self.role}, lengths={list(self.spec.lengths)})"
