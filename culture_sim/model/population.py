"""The arms of a run: their checked descriptions, per-arm arrays and seeded traditions.

A :class:`Population` is what every part of the model reads about the arms (descriptions,
joint counts and lengths, roles, generations); :class:`Controls` are the arrays the model
writes at each window boundary and the engine reads (modes, models attended to, scripts).
Both are made once by :func:`population` and :func:`controls`; turnover and embodiment
schedules change ``specs``, ``n_joints``, ``lengths`` and ``birth`` in place.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..engine import IDLE
from ..measures.traditions import TraditionLabeller
from .agents import AgentSpec
from .transmission import NOISE_UNIFORMS, TurnoverSettings

__all__ = ["Controls", "Population", "Traditions", "controls", "population", "traditions"]


@dataclass
class Population:
    """The arms, in order, and what the model reads about them.

    Attributes:
        specs: Their descriptions (turnover replaces a newcomer's with its lengths).
        ids, index: Their ids and ``{id: index}``.
        T, step, exposures, protocol: Ticks per exposure, joint step (degrees), exposures,
            ``concurrent`` or ``generational``.
        n_joints, lengths: Each arm's joint count and segment lengths now, ``(n, n_max)``.
        demonstrators, imitators: Indices of those with and without a scripted behaviour.
        is_demo, ideal, sync: Per arm: a demonstrator; an ideal learner (scripted from what
            it attends to); restarted outstretched at each window start.
        generation: Hops from the nearest demonstrator (``None``: none reaches it).
        origin: The nearest demonstrator upstream (ties: the first in agent order; -1: none,
            and for demonstrators).
        birth: The exposure at which each node's current occupant arrived.
    """

    specs: list[AgentSpec]
    ids: list[str]
    index: dict[str, int]
    T: int
    step: int
    exposures: int
    protocol: str
    n_joints: np.ndarray
    lengths: np.ndarray
    demonstrators: list[int]
    imitators: np.ndarray
    is_demo: np.ndarray
    ideal: np.ndarray
    sync: np.ndarray
    generation: list
    origin: np.ndarray
    birth: np.ndarray

    @property
    def n_agents(self) -> int:
        """The number of arms."""
        return len(self.specs)

    @property
    def n_max(self) -> int:
        """The most joints an arm may have."""
        return self.lengths.shape[1]

    @property
    def final_exposure(self) -> int:
        """The exposure whose behaviour a run ends with (generational: the demonstration)."""
        return self.exposures if self.protocol == "generational" else self.exposures - 1

    def lengths_now(self, i: int) -> tuple[float, ...]:
        """Arm ``i``'s segment lengths now."""
        return tuple(self.lengths[i, : self.n_joints[i]].tolist())


def check_ids(specs: Sequence[AgentSpec]) -> list[str]:
    """The agents' ids, which must be distinct."""
    ids = [s.id for s in specs]
    if len(set(ids)) != len(ids):
        dup = sorted({i for i in ids if ids.count(i) > 1})
        raise ValueError(f"duplicate agent ids: {dup}")
    return ids


def check_specs(specs, observed: list[int], step: int, exposures: int) -> None:
    """Check the arms against the graph (``observed``: each agent's in-degree).

    Demonstrators' behaviours in the action alphabet, every imitator observing somebody,
    embodiment schedules keeping the joint count.
    """
    for s, models in zip(specs, observed, strict=True):
        if s.is_demonstrator:
            b = np.asarray(s.behaviour)
            if b.ndim != 2 or b.shape[1] != len(s.lengths) or len(b) == 0:
                raise ValueError(
                    f"agent {s.id}: behaviour actions must have {len(s.lengths)} joint changes each"
                )
            if not np.all(np.isin(b, (-step, 0, step))):
                raise ValueError(
                    f"agent {s.id}: behaviour values must be in {{-{step}, 0, {step}}}"
                )
        elif models == 0:
            raise ValueError(
                f"imitator {s.id} observes nobody: give it an in-edge (u -> v means v observes u)"
            )
        if s.schedule is not None:
            for e in range(exposures):
                lengths = s.schedule.lengths_at(e, s.lengths)
                if len(lengths) != len(s.lengths) or min(lengths) <= 0:
                    raise ValueError(
                        f"agent {s.id}: the embodiment schedule gives "
                        f"lengths {list(lengths)} at exposure {e}; it must "
                        "keep the joint count and positive lengths"
                    )


def exposure_ticks(specs, demonstrators: list[int], default: int) -> int:
    """Ticks per exposure: the demonstrators' behaviours' length (all equal), or ``default``."""
    lens = {len(specs[i].behaviour) for i in demonstrators}
    if len(lens) > 1:
        raise ValueError(
            "all demonstrators' behaviours must have the same length "
            f"(one exposure); got lengths {sorted(lens)}"
        )
    return lens.pop() if lens else int(default)


def newcomer_joints(turnover: TurnoverSettings | None) -> int:
    """Most joints a newcomer may have (0: newcomers keep the node's embodiment)."""
    if turnover is not None and turnover.embodiment == "population":
        return max(len(lengths) for lengths, _ in turnover.embodiments)
    return 0


def population(specs, ids, protocol, T, step, exposures, turnover, generations) -> Population:
    """The :class:`Population` of checked ``specs`` (``generations``: hops and origins)."""
    n = len(specs)
    n_joints = np.array([len(s.lengths) for s in specs], dtype=np.int64)
    lengths = np.zeros((n, max(int(n_joints.max()), newcomer_joints(turnover))))
    for i, s in enumerate(specs):
        lengths[i, : len(s.lengths)] = s.lengths
    demonstrators = [i for i, s in enumerate(specs) if s.is_demonstrator]
    generation, origin = generations
    return Population(
        specs=specs,
        ids=ids,
        index={a: i for i, a in enumerate(ids)},
        T=T,
        step=step,
        exposures=exposures,
        protocol=protocol,
        n_joints=n_joints,
        lengths=lengths,
        demonstrators=demonstrators,
        imitators=np.array([i for i in range(n) if not specs[i].is_demonstrator], np.int64),
        is_demo=np.array([s.is_demonstrator for s in specs], dtype=bool),
        ideal=np.array([s.is_ideal for s in specs], dtype=bool),
        sync=np.array(
            [s.is_ideal or (not s.is_demonstrator and s.alice.synchronize) for s in specs],
            dtype=bool,
        ),
        generation=generation,
        origin=origin,
        birth=np.zeros(n, dtype=np.int64),
    )


@dataclass
class Controls:
    """What the model sets at each window boundary and the engine reads.

    ``mode`` (IDLE, SCRIPTED, LEARN, EXPLOIT), ``attend`` (the model watched, -1: none) and
    ``start`` (first window tick) per arm; ``script``: the behaviour each performs when
    scripted. ``u_offset``, ``noise``, ``noise_offset``: where each arm's uniforms start in
    a tick's row of ``n_uniforms`` (proposals, then copy noise).
    """

    mode: np.ndarray
    attend: np.ndarray
    start: np.ndarray
    script: list
    u_offset: np.ndarray
    noise: np.ndarray
    noise_offset: np.ndarray
    n_uniforms: int


def controls(pop: Population, turnover: TurnoverSettings | None) -> Controls:
    """Idle arms, the demonstrators' scripts, and the layout of each tick's uniforms."""
    n, specs = pop.n_agents, pop.specs
    u_offset = np.zeros(n, dtype=np.int64)
    total = 0
    for i, s in enumerate(specs):
        if not s.is_demonstrator and not s.is_ideal and s.alice.generator == "random":
            u_offset[i] = total
            # a proposal is a sequence of up to `imitator` actions (granularity); a
            # newcomer (turnover) may have more joints than the node's first occupant
            joints = max(len(s.lengths), newcomer_joints(turnover))
            total += s.alice.proposals * joints * s.alice.granularity.imitator
    # copy noise reads its uniforms after the proposals' (no noise: the same stream)
    noise = np.zeros(n)
    noise_offset = np.zeros(n, dtype=np.int64)
    for i, s in enumerate(specs):
        if not s.is_demonstrator and not s.is_ideal and s.transmission.noise > 0:
            noise[i] = s.transmission.noise
            noise_offset[i] = total
            total += NOISE_UNIFORMS
    return Controls(
        mode=np.full(n, IDLE, dtype=np.int64),
        attend=np.full(n, -1, dtype=np.int64),
        start=np.zeros(n, dtype=np.int64),
        script=[s.behaviour for s in specs],
        u_offset=u_offset,
        noise=noise,
        noise_offset=noise_offset,
        n_uniforms=total,
    )


@dataclass
class Traditions:
    """The seeded traditions: the labeller, each demonstrator's code, initial behaviours'.

    ``seed_code``: ``{demonstrator: its tradition code}``; ``initial_label``: ``{agent: the
    label of its initial behaviour}``.
    """

    labeller: TraditionLabeller
    seed_code: dict[int, int]
    initial_label: dict[int, str]

    def codes(self, n: int) -> np.ndarray:
        """``(n,)``: the tradition code each demonstrator performs (-1: an imitator)."""
        out = np.full(n, -1, dtype=np.int64)
        for j, c in self.seed_code.items():
            out[j] = c
        return out


def check_initial(pop: Population) -> dict[int, str]:
    """Initial behaviours: one exposure of the arm's own joints, in the action alphabet.

    Returns ``{agent: the label its initial behaviour asks for}``.
    """
    T, step = pop.T, pop.step
    labels: dict[int, str] = {}
    for i, s in enumerate(pop.specs):
        if s.initial is None:
            continue
        b = np.asarray(s.initial)
        if b.shape != (T, len(s.lengths)):
            raise ValueError(
                f"agent {s.id}: an initial behaviour of {T} actions (one exposure) "
                f"of {len(s.lengths)} joint changes each, got shape {b.shape}"
            )
        if not np.all(np.isin(b, (-step, 0, step))):
            raise ValueError(
                f"agent {s.id}: initial behaviour values must be in {{-{step}, 0, {step}}}"
            )
        labels[i] = s.initial_label or s.id
    return labels


def initial_seeds(pop: Population, initial_label: dict[int, str]) -> list[tuple]:
    """The initial behaviours as seeded traditions: one per label, its first arm's."""
    taken = {pop.specs[i].id for i in pop.demonstrators}
    seeds = []
    for i, label in initial_label.items():
        if label not in taken:
            taken.add(label)
            seeds.append((label, pop.specs[i].lengths, pop.specs[i].initial))
    return seeds


def traditions(pop: Population, acquired_identity: float, acquired_disparity: float) -> Traditions:
    """The labeller seeded with the demonstrators' behaviours, then the initial behaviours.

    An initial behaviour equal to a demonstrator's (or an earlier seed's) takes its label.
    """
    initial_label = check_initial(pop)
    seeds = initial_seeds(pop, initial_label)
    specs, demos = pop.specs, pop.demonstrators
    labeller = TraditionLabeller(
        [(specs[i].id, specs[i].lengths, specs[i].behaviour) for i in demos] + seeds,
        acquired_identity=acquired_identity,
        acquired_disparity=acquired_disparity,
        step=pop.step,
    )
    labels = labeller.seed_label
    label_of = {sd[0]: g for sd, g in zip(seeds, labels[len(demos) :], strict=True)}
    for i, label in initial_label.items():
        initial_label[i] = label_of.get(label, label)
    seed_code = {
        i: labeller.traditions.index(lab)
        for i, lab in zip(demos, labels[: len(demos)], strict=True)
    }
    return Traditions(labeller, seed_code, initial_label)
