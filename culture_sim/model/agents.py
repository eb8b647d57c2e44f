"""Arm agents: demonstrators with a scripted behaviour, and ALICE imitators (§6, §8).

An :class:`AgentSpec` is plain data describing one arm (what a scenario file lists); the model
turns each into an :class:`ArmAgent`, the Mesa agent users inspect. The agents' numbers (pose,
library sizes) live in the model's engine, so that thousands of them step as arrays; the agent
is a view onto its row.
"""

from __future__ import annotations

import mesa
import numpy as np

from .specs import AgentSpec, EmbodimentSchedule

__all__ = ["AgentSpec", "ArmAgent", "EmbodimentSchedule"]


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
