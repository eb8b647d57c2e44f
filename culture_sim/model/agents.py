"""Arm agents: demonstrators with a scripted behaviour, and ALICE imitators (§6, §8).

An :class:`AgentSpec` is plain data describing one arm (what a scenario file lists); the model
turns each into an :class:`ArmAgent`, the Mesa agent users inspect. The agents' numbers (pose,
library sizes) live in the model's engine, so that thousands of them step as arrays; the agent
is a view onto its row. What an agent did in its last finished exposure (``exposure``,
``error``, ``library_keys``, ``distinct_actions``, ``attended``, ``tradition``,
``acquired``) is what its row of the exposures table says, and what the DataCollector's
agent reporters read.

Mesa's ``AgentSet`` selects among them, e.g.
``model.agents.select(lambda a: a.role == "imitator").agg("error", max)``.
"""

from __future__ import annotations

import itertools
import weakref

import mesa
import numpy as np

from ..rabit.arm import forward_kinematics
from .specs import AgentSpec, EmbodimentSchedule

__all__ = ["AgentSpec", "ArmAgent", "EmbodimentSchedule"]


class _IdCounters(weakref.WeakKeyDictionary):
    """Mesa's per-model counters of agent ids (from 1), holding the models weakly.

    ``mesa.Agent`` keeps them in a class-level dict keyed by the model, which kept every
    model, and so every population's arrays, graph and rows, alive until the process ended.
    """

    def __getitem__(self, model) -> itertools.count:
        try:
            return super().__getitem__(model)
        except KeyError:
            self[model] = counter = itertools.count(1)
            return counter


class ArmAgent(mesa.Agent):
    """A Rabit arm in the model: a demonstrator or an ALICE imitator.

    Attributes:
        spec: The arm's description.
        index: Its row in the engine's arrays.
        generation: Graph distance from the nearest demonstrator (``None`` if unreachable).
    """

    _ids = _IdCounters()  # (read by mesa.Agent.__init__)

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
    def pose(self) -> np.ndarray:
        """The ``(x, y)`` end of every segment in the current state (last row: the tip)."""
        return forward_kinematics(self.lengths, self.state)

    @property
    def library_size(self) -> tuple[int, int]:
        """``(keys, actions)`` in the correspondence library now (zeros for demonstrators)."""
        keys, actions = self.model.engine.library_counts([self.index])
        return int(keys[0]), int(actions[0])

    @property
    def attending(self) -> str | None:
        """The id of the model this arm attends to now (``None``: demonstrator, or idle)."""
        j = int(self.model.attend[self.index])
        return None if j < 0 else self.model.specs[j].id

    # --- the last finished exposure (its row of the exposures table) ------------------
    @property
    def exposure(self) -> int | None:
        """Number of the last finished exposure (``None`` before the first)."""
        e = int(self.model.recorder.latest.exposure[self.index])
        return None if e < 0 else e

    @property
    def error(self) -> float | None:
        """Mean imitation error of the last finished exposure (``None``: demonstrator)."""
        e = float(self.model.recorder.latest.error[self.index])
        return None if np.isnan(e) else e

    @property
    def library_keys(self) -> int | None:
        """Library entries at the end of the last finished exposure (``None``: demonstrator)."""
        k = int(self.model.recorder.latest.keys[self.index])
        return None if k < 0 else k

    @property
    def distinct_actions(self) -> int | None:
        """Distinct actions performed in the last finished exposure."""
        k = int(self.model.recorder.latest.distinct[self.index])
        return None if k < 0 else k

    @property
    def attended(self) -> str | None:
        """The id of the model attended to in the last finished exposure."""
        j = int(self.model.recorder.latest.model[self.index])
        return None if j < 0 else self.model.specs[j].id

    @property
    def tradition(self) -> str | None:
        """The tradition performed in the last finished exposure (the exposures row's label).

        A demonstrator's id for a seeded tradition, else an emergent class ``e1``, ``e2``, ...
        (:mod:`culture_sim.measures.traditions`); ``None`` before the first exposure.
        """
        e = int(self.model.recorder.latest.exposure[self.index])
        code = int(self.model.recorder.history.tradition[self.index, e]) if e >= 0 else -1
        return None if code < 0 else self.model.labeller.names[code]

    @property
    def acquired(self) -> bool | None:
        """Whether the last finished exposure performed a demonstrator's tradition.

        The exposures row's ``acquired`` (:mod:`culture_sim.measures.traditions`); ``None``
        for a demonstrator and before the first exposure.
        """
        e = int(self.model.recorder.latest.exposure[self.index])
        if e < 0 or self.spec.is_demonstrator:
            return None
        return bool(self.model.recorder.history.acquired[self.index, e])

    @property
    def phase_identity_to_origin(self) -> float | None:
        """The last finished exposure's identity to the origin at the best cyclic shift.

        The exposures row's ``phase_identity_to_origin`` (``None``: no origin of this arm's
        joint count, a demonstrator, or before the first exposure).
        """
        x = float(self.model.last_phase_identity[self.index])
        return None if np.isnan(x) else x

    def __repr__(self) -> str:
        return f"ArmAgent({self.name!r}, {self.role}, lengths={self.lengths.tolist()})"
