"""What a model and an engine agree on: modes, the arrays handed over, the Block handed back.

The model decides *when* things happen (exposure windows, resets, attention, embodiment
changes); an engine does *what* happens at each tick, for all agents at once and synchronously:
every agent perceives what its model did on the previous tick, and all updates are committed
together, so the result does not depend on the order of the agents.

The model builds one :class:`EngineArrays` and hands it to the engine's constructor. The
control arrays in it are shared, not copied: the model writes them between blocks and the
engine reads them during the next :meth:`Engine.run`:

``mode[i]``
    :data:`IDLE` (waits for its first percept), :data:`SCRIPTED` (performs ``script[i]``),
    :data:`LEARN` (ALICE step with exploration), :data:`EXPLOIT` (ALICE step, library
    actions only).
``attend[i]``
    Index of the agent it perceives (-1: none).
``start[i]``
    First tick of its first exposure window; a script plays ``script[i][(t - start) % T]``.
``lengths[i, :n_joints[i]]``
    Current segment lengths; after changing them the model calls :meth:`Engine.set_lengths`.
``u_offset[i]``
    Where its random proposals start in the tick's row of uniforms.
``noise[i]``, ``noise_offset[i]``
    Copy noise: the per-tick probability that one joint of the executed action is redrawn
    (:func:`perturb`), and where its :data:`NOISE_UNIFORMS` uniforms start in the row.

Everything else an engine may learn about the agents (settings, embodiment) is fixed for
the model's life.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import Protocol

import numpy as np

from ..alice.settings import AliceSettings
from ..rabit.metrics import metric_spans

__all__ = [
    "IDLE",
    "SCRIPTED",
    "LEARN",
    "EXPLOIT",
    "BUILTIN_GENERATORS",
    "Block",
    "Bounds",
    "Engine",
    "EngineArrays",
    "WindowBuffers",
    "embodiment_spans",
    "NOISE_UNIFORMS",
    "perturb",
]

#: Uniforms of a tick's row a noisy imitator uses: whether, which joint, the new value.
NOISE_UNIFORMS = 3


def perturb(action: np.ndarray, u: np.ndarray, noise: float) -> np.ndarray:
    """The executed action after copy noise (``action`` in units of the step: -1, 0, 1).

    ``u`` holds the tick's :data:`NOISE_UNIFORMS` uniforms of this imitator: with probability
    ``noise`` (``u[0] < noise``) joint ``floor(u[1] * n)`` is redrawn as ``floor(u[2] * 3) - 1``.
    The compiled engine repeats these operations exactly.

    Examples:
        >>> perturb(np.array([1, 1, 1]), np.array([0.1, 0.5, 0.0]), 0.2).tolist()
        [1, -1, 1]
        >>> perturb(np.array([1, 1, 1]), np.array([0.3, 0.5, 0.0]), 0.2).tolist()
        [1, 1, 1]
    """
    out = np.array(action, copy=True)
    if u[0] < noise:
        q = int(math.floor(u[1] * len(out)))
        out[q] = int(math.floor(u[2] * 3)) - 1
    return out


#: Modes of an agent during a block (``EngineArrays.mode``).
IDLE, SCRIPTED, LEARN, EXPLOIT = 0, 1, 2, 3

#: Generating mechanisms both engines run (registered ones run on the reference engine only).
BUILTIN_GENERATORS = ("random", "exhaustive")


@lru_cache(maxsize=4096)
def embodiment_spans(lengths: tuple[float, ...], step: int) -> np.ndarray:
    """``(span_action, span_state, span_effect)`` of one embodiment (cached: few distinct)."""
    return metric_spans(lengths, step)


@dataclass
class EngineArrays:
    """The arrays a model hands its engine (``N`` agents, at most ``n_max`` joints).

    Attributes:
        step: Joint angle step in degrees.
        n_joints: ``(N,)`` joint counts.
        lengths: ``(N, n_max)`` current segment lengths (zero-padded; shared, see above).
        mode: ``(N,)`` modes (shared).
        attend: ``(N,)`` the agent each one perceives, -1 for none (shared).
        start: ``(N,)`` first tick of each agent's first window (shared).
        u_offset: ``(N,)`` offsets of the random proposals in a tick's uniforms.
        script: Per agent, the ``(T, n_joints)`` actions in degrees it performs when
            scripted, or ``None`` (shared list: the generational protocol fills it in).
        settings: Per agent, its :class:`~culture_sim.alice.settings.AliceSettings`, or
            ``None`` for a demonstrator.
        agent_seed: Seed of the agents' own generators (registered generating mechanisms).
        ticks_per_exposure: ``T``, the length of every exposure window (granularity cuts a
            window into segments from its start).
        noise: ``(N,)`` copy-noise probabilities (``None``: no noise).
        noise_offset: ``(N,)`` offsets of the noise uniforms in a tick's row.
        known: Per agent, the ``(T, n_joints)`` actions in degrees of a behaviour its library
            starts knowing (:meth:`~culture_sim.alice.imitator.Imitator.learn_known`), or
            ``None``; ``None`` for none at all.
    """

    step: int
    n_joints: np.ndarray
    lengths: np.ndarray
    mode: np.ndarray
    attend: np.ndarray
    start: np.ndarray
    u_offset: np.ndarray
    script: list
    settings: list[AliceSettings | None]
    agent_seed: int
    ticks_per_exposure: int = 72
    noise: np.ndarray | None = None
    noise_offset: np.ndarray | None = None
    known: list | None = None

    def __post_init__(self):
        if self.noise is None:
            self.noise = np.zeros(len(self.n_joints))
        if self.noise_offset is None:
            self.noise_offset = np.zeros(len(self.n_joints), dtype=np.int64)

    @property
    def n_agents(self) -> int:
        """Number of agents ``N``."""
        return len(self.n_joints)

    @property
    def n_max(self) -> int:
        """Largest joint count."""
        return self.lengths.shape[1]

    def spans_of(self, i: int) -> np.ndarray:
        """``(span_action, span_state, span_effect)`` of arm ``i``'s current embodiment."""
        return embodiment_spans(tuple(self.lengths[i, : self.n_joints[i]].tolist()), self.step)


@dataclass
class Bounds:
    """Window boundaries inside a block, performed by the engine (``M`` entries).

    An engine whose ``takes_bounds`` is true (the compiled one) takes, in ``run``, the
    window boundaries the model would otherwise handle between two blocks, when they only
    restart arms: before stepping tick ``tick[m]`` of the block it puts arm ``agent[m]``
    back in the outstretched state if ``reset[m]``, after noting its library's size (what
    the closing window reports). Entries are in the order the model would handle them: by
    tick, then agent.

    Attributes:
        tick: ``(M,)`` ticks relative to the block's first, non-decreasing, in ``1 .. B - 1``.
        agent: ``(M,)`` the agent at each boundary.
        reset: ``(M,)`` whether it restarts outstretched.
    """

    tick: np.ndarray
    agent: np.ndarray
    reset: np.ndarray


@dataclass
class Block:
    """What every agent did at each tick of a block (``B`` ticks, ``N`` agents).

    Attributes:
        actions: ``(B, N, n_max)`` executed actions in degrees (zero-padded; zero when idle).
        states: ``(B, N, n_max)`` states after the action.
        tips: ``(B, N, 2)`` tip positions after the action.
        errors: ``(B, N, 4)`` ``error, error_action, error_state, error_effect`` (NaN when the
            agent did not imitate).
        keys: With :class:`Bounds`, ``(M,)`` each entry's library keys at its boundary.
        library_actions: With :class:`Bounds`, ``(M,)`` each entry's library actions there.
    """

    actions: np.ndarray
    states: np.ndarray
    tips: np.ndarray
    errors: np.ndarray
    keys: np.ndarray | None = None
    library_actions: np.ndarray | None = None


@dataclass
class WindowBuffers:
    """The model's open windows, which an engine with a ``fold`` fills from a block.

    Attributes:
        beh: ``(N, T, n_max)`` each agent's actions at each tick of its window (written).
        seen: ``(N, T, n_max)`` what it saw of its model (written; the dtype of ``beh``).
        err: ``(N, 4)`` the windows' error sums (added to).
        last_actions: ``(N, n_max)`` the actions of the tick before the block.
    """

    beh: np.ndarray
    seen: np.ndarray
    err: np.ndarray
    last_actions: np.ndarray


class Engine(Protocol):
    """What the model calls on an engine (both engines give the same numbers bit for bit)."""

    #: ``reference`` or ``fast``.
    name: str

    def reset(self, idx) -> None:
        """Put arms ``idx`` back in the outstretched initial state."""
        ...

    def set_lengths(self, idx) -> None:
        """Take arms ``idx``'s lengths from ``EngineArrays.lengths`` (embodiment change)."""
        ...

    def replace(self, idx) -> None:
        """Naive learners take over imitators ``idx`` (turnover).

        Empty library, outstretched, with ``EngineArrays.lengths``.
        """
        ...

    def state_of(self, i: int) -> np.ndarray:
        """Current state of arm ``i`` in degrees."""
        ...

    def library_counts(self, idx) -> tuple[np.ndarray, np.ndarray]:
        """``(keys, actions)`` of each arm's library (zero for demonstrators)."""
        ...

    def run(self, t0: int, t1: int, uniforms: np.ndarray) -> Block:
        """Step all agents through ticks ``t0 .. t1 - 1`` with ``(t1 - t0, U)`` uniforms.

        An engine whose ``takes_bounds`` attribute is true also takes ``bounds=`` (:class:`Bounds`)
        and performs those window boundaries inside the block.
        """
        ...
