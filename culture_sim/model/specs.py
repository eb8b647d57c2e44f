"""Plain data describing arms: what a scenario lists, before any Mesa model exists.

Kept free of Mesa so that validating a scenario stays fast to import.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from ..alice.settings import AliceSettings
from .transmission import TransmissionSettings

__all__ = ["AgentSpec", "EmbodimentSchedule", "LEARNERS"]

#: How an arm that is not a demonstrator learns: ALICE, or the ideal copier of discrete traits.
LEARNERS = ("alice", "ideal")


@dataclass(frozen=True)
class EmbodimentSchedule:
    """Segment lengths changing at exposure boundaries (§7.4; docs/alice.md §8).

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
        shifted = EmbodimentSchedule(
            every=then.every, add=then.add, until=then.until, start=then_start, then=then.then
        )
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
        transmission: Whom the imitator attends to and its copy noise (ignored for
            demonstrators).
        learner: One of :data:`LEARNERS`: ``alice`` learns by ALICE; ``ideal`` performs, in
            each exposure, exactly the behaviour its model showed in the model's last one
            (mapped through the correspondence onto another embodiment).
        initial: ``(T, n)`` actions in degrees the learner has performed before its first
            exposure, or ``None`` (it starts outstretched, knowing nothing). An ALICE
            learner's library starts knowing it (``Imitator.learn_known``; granularity with
            ``model == imitator`` only).
        initial_label: The tradition label of ``initial`` (its name in the scenario).
    """

    id: str
    lengths: tuple[float, ...]
    behaviour: np.ndarray | None = None
    alice: AliceSettings = field(default_factory=AliceSettings)
    schedule: EmbodimentSchedule | None = None
    transmission: TransmissionSettings = field(default_factory=TransmissionSettings)
    learner: str = "alice"
    initial: np.ndarray | None = None
    initial_label: str | None = None

    def __post_init__(self):
        if self.learner not in LEARNERS:
            raise ValueError(f"learner must be one of {', '.join(LEARNERS)}, got {self.learner!r}")
        if self.initial is not None and self.is_demonstrator:
            raise ValueError(
                f"agent {self.id}: an initial behaviour is for a learner (a demonstrator "
                "performs its own)"
            )
        g = self.alice.granularity
        if self.initial is not None and self.learner == "alice" and g.model != g.imitator:
            raise ValueError(
                f"agent {self.id}: an initial behaviour of an ALICE learner needs granularity "
                f"model == imitator (got {g.model} and {g.imitator})"
            )

    @property
    def is_ideal(self) -> bool:
        """Whether this is an ideal learner (a copier of discrete traits)."""
        return not self.is_demonstrator and self.learner == "ideal"

    @property
    def is_demonstrator(self) -> bool:
        """Whether this arm performs a scripted behaviour."""
        return self.behaviour is not None
