"""The reference engine: one ALICE imitator per arm, stepped in plain Python.

:class:`ReferenceEngine` is the readable one: one :class:`~culture_sim.alice.imitator.Imitator`
per arm. The compiled engine (:mod:`culture_sim.engine.fast`) must produce the same numbers
bit for bit; the tests compare them. What it is handed and what it returns:
:mod:`culture_sim.engine.contract`.
"""

from __future__ import annotations

import numpy as np

from ..alice.generators import GENERATORS, digits_to_actions
from ..alice.imitator import Imitator, make_percept
from ..alice.library import pose
from ..alice.segments import Segment, answer_length, spread
from ..rabit.arm import angle_table
from .contract import IDLE, LEARN, NOISE_UNIFORMS, SCRIPTED, Block, EngineArrays, perturb

__all__ = ["ReferenceEngine"]


class ReferenceEngine:
    """Plain-Python engine: clear, slow, and the definition the compiled engine must match."""

    name = "reference"
    #: window boundaries are the model's, between blocks (no ``bounds`` in :meth:`run`)
    takes_bounds = False

    def __init__(self, arrays: EngineArrays):
        self.arrays = a = arrays
        n, nmax = a.n_agents, a.n_max
        self.step = a.step
        self.cos, self.sin = angle_table(self.step)
        self.state = np.zeros((n, nmax), dtype=np.int64)
        self.prev_action = np.zeros((n, nmax), dtype=np.int64)
        self.prev_state = np.zeros((n, nmax), dtype=np.int64)
        self.prev_effect = np.zeros((n, 2))
        #: The order agents are visited in within a tick; any order gives the same results.
        self.order = list(range(n))
        self.imitators: dict[int, Imitator] = {}
        for i, settings in enumerate(a.settings):
            if settings is not None:
                lengths = tuple(a.lengths[i, : a.n_joints[i]].tolist())
                self.imitators[i] = Imitator(settings, lengths, self.step)
                if a.known is not None and a.known[i] is not None:
                    self.imitators[i].learn_known(a.known[i], a.spans_of(i))
        self._agent_rngs: dict[int, np.random.Generator] = {}
        # Granularity: every arm's last K (action, state after, effect), newest last, for the
        # imitators that read segments of K model actions; and their planned sequences.
        segmenting = [
            imi for imi in self.imitators.values() if not imi.settings.granularity.is_default
        ]
        self.recent_len = max([0] + [imi.settings.granularity.model for imi in segmenting])
        zero = ([0] * nmax, [0] * nmax, (0.0, 0.0))
        self.recent = [[zero] * self.recent_len for _ in range(n)]
        self.plans: dict[int, tuple[list, tuple]] = {}

    # --- control between blocks -------------------------------------------------------
    def reset(self, idx) -> None:
        """Put arms back in the outstretched initial state."""
        for i in np.atleast_1d(idx):
            self.state[i] = 0
            if i in self.imitators:
                self.imitators[i].reset()

    def set_lengths(self, idx) -> None:
        """Take the arms' current lengths from the model (embodiment change)."""
        m = self.arrays
        for i in np.atleast_1d(idx):
            if i in self.imitators:
                self.imitators[i].set_lengths(m.lengths[i, : m.n_joints[i]])

    def replace(self, idx) -> None:
        """Naive learners take over imitators ``idx``.

        Empty library, outstretched, with the current lengths (an arm without ALICE
        settings, which the model scripts, is only put outstretched).
        """
        m = self.arrays
        for i in np.atleast_1d(idx).tolist():
            lengths = tuple(m.lengths[i, : m.n_joints[i]].tolist())
            if m.settings[i] is not None:
                self.imitators[i] = Imitator(m.settings[i], lengths, self.step)
            self.state[i] = 0

    def state_of(self, i: int) -> np.ndarray:
        """Current state of arm ``i``."""
        return self.state[i, : self.arrays.n_joints[i]].copy()

    def library_counts(self, idx) -> tuple[np.ndarray, np.ndarray]:
        """``(keys, actions)`` of each arm's library (zero for demonstrators)."""
        idx = np.atleast_1d(idx)
        keys = np.zeros(len(idx), dtype=np.int64)
        acts = np.zeros(len(idx), dtype=np.int64)
        for j, i in enumerate(idx):
            imi = self.imitators.get(int(i))
            if imi is not None:
                keys[j] = len(imi.library)
                acts[j] = imi.library.n_actions
        return keys, acts

    # --- the hot path ---------------------------------------------------------------
    def run(self, t0: int, t1: int, uniforms: np.ndarray) -> Block:
        """Step all agents through ticks ``t0 .. t1 - 1``.

        Args:
            t0: First tick.
            t1: One past the last tick.
            uniforms: ``(t1 - t0, U)`` uniforms in ``[0, 1)`` for the random proposals.
        """
        m = self.arrays
        n, nmax, b = m.n_agents, m.n_max, t1 - t0
        out = Block(
            np.zeros((b, n, nmax), np.int64),
            np.zeros((b, n, nmax), np.int64),
            np.zeros((b, n, 2)),
            np.full((b, n, 4), np.nan),
        )
        for k in range(b):
            new_action = np.zeros_like(self.prev_action)
            new_effect = np.zeros_like(self.prev_effect)
            for i in self.order:
                action = self._action(i, t0 + k, uniforms[k], out.errors[k])
                new_action[i, : len(action)] = action
                new_effect[i], out.tips[k, i] = self._move(i, action)
            self.prev_action = new_action
            self.prev_state = self.state.copy()
            self.prev_effect = new_effect
            if self.recent_len:  # someone reads segments (even of one model action)
                for i in range(n):
                    entry = (new_action[i].tolist(), self.state[i].tolist(), tuple(new_effect[i]))
                    self.recent[i] = self.recent[i][1:] + [entry]
            out.actions[k] = new_action
            out.states[k] = self.state
        return out

    def _action(self, i: int, t: int, u_row: np.ndarray, errors: np.ndarray) -> list:
        """What arm ``i`` does at tick ``t`` (degrees); an imitator's errors go to ``errors[i]``."""
        m = self.arrays
        mode = m.mode[i]
        if mode == IDLE:
            return [0] * int(m.n_joints[i])
        if mode == SCRIPTED:
            script = m.script[i]
            return script[(t - m.start[i]) % len(script)].tolist()
        if self.imitators[i].settings.granularity.is_default:
            action, errors[i] = self._imitate(i, t, u_row, mode == LEARN)
        else:
            action, errors[i] = self._imitate_segment(i, t, u_row, mode == LEARN)
        if m.noise[i] > 0:  # what the arm does, not what it learned
            lo = int(m.noise_offset[i])
            digits = np.array(action) // self.step
            noisy = perturb(digits, u_row[lo : lo + NOISE_UNIFORMS], m.noise[i])
            action = (noisy * self.step).tolist()
        return action

    def _move(self, i: int, action: list) -> tuple[tuple[float, float], tuple[float, float]]:
        """Arm ``i`` performs ``action``: its new state; returns its effect and its tip."""
        m = self.arrays
        nj = int(m.n_joints[i])
        lengths = tuple(m.lengths[i, :nj].tolist())
        st = self.state[i, :nj].tolist()
        before = pose(lengths, st, self.cos, self.sin, self.step)[-1]
        after_state = [(s + a) % 360 for s, a in zip(st, action, strict=True)]
        after = pose(lengths, after_state, self.cos, self.sin, self.step)[-1]
        self.state[i, :nj] = after_state
        return (after[0] - before[0], after[1] - before[1]), after

    def agent_rng(self, i: int) -> np.random.Generator:
        """Arm ``i``'s own generator, for registered generating mechanisms."""
        if i not in self._agent_rngs:
            self._agent_rngs[i] = np.random.default_rng([self.arrays.agent_seed, i])
        return self._agent_rngs[i]

    def _proposals(self, i: int, u_row: np.ndarray, nj: int, length: int) -> list:
        """The generating mechanism's proposals: lists of ``length`` actions (degrees)."""
        settings = self.imitators[i].settings
        count = settings.proposals
        if settings.generator == "random":
            lo = int(self.arrays.u_offset[i])
            digits = digits_to_actions(u_row[lo : lo + count * nj * length], nj)
        else:
            digits = GENERATORS[settings.generator].propose(self.agent_rng(i), nj, count * length)
            if settings.generator == "exhaustive" and length > 1:  # every sequence
                if len(digits) ** length > 3**12:
                    raise ValueError(
                        f"exhaustive sequences of {length} actions of {nj} joints: "
                        f"{len(digits) ** length} candidates per segment is too many"
                    )
                grid = np.stack(np.meshgrid(*[np.arange(len(digits))] * length, indexing="ij"))
                digits = digits[grid.reshape(length, -1).T.reshape(-1)]
        return (digits * self.step).reshape(-1, length, nj).tolist()

    def _imitate_segment(self, i: int, t: int, u_row: np.ndarray, explore: bool):
        """Granularity: decide on a sequence at each segment start, then play it back."""
        m = self.arrays
        imi = self.imitators[i]
        g = imi.settings.granularity
        T = m.ticks_per_exposure
        tau = int((t - m.start[i]) % T)
        if tau % g.model == 0 or i not in self.plans:
            j = int(m.attend[i])
            nj, nm = int(m.n_joints[i]), int(m.n_joints[j])
            r = min(g.model, T - tau)
            lengths, spans = m.lengths[j, :nm], m.spans_of(j)
            # segment action v was made v - k + 1 ticks before the model's last one
            recent = self.recent[j][self.recent_len - g.model :][:r]
            seg = Segment(
                tuple(
                    make_percept(lengths, a[:nm], s[:nm], e, spans, self.cos, self.sin, self.step)
                    for a, s, e in recent
                )
            )
            proposals = self._proposals(i, u_row, nj, answer_length(r, g.model, g.imitator))
            imi.state = tuple(self.state[i, :nj].tolist())
            sequence, errors = imi.step_segment(seg, proposals, explore=explore)
            self.plans[i] = (spread(sequence, r), errors)
        plan, errors = self.plans[i]
        acts = plan.pop(0) if plan else []
        nj = int(m.n_joints[i])
        return [sum(a[q] for a in acts) for q in range(nj)], errors

    def _imitate(self, i: int, t: int, u_row: np.ndarray, explore: bool):
        m = self.arrays
        j = int(m.attend[i])
        nj, nm = int(m.n_joints[i]), int(m.n_joints[j])
        p = make_percept(
            m.lengths[j, :nm],
            self.prev_action[j, :nm],
            self.prev_state[j, :nm],
            self.prev_effect[j],
            m.spans_of(j),
            self.cos,
            self.sin,
            self.step,
        )
        imi = self.imitators[i]
        settings = imi.settings
        mech = GENERATORS[settings.generator]
        if settings.generator == "random":
            lo = int(m.u_offset[i])
            digits = digits_to_actions(u_row[lo : lo + settings.proposals * nj], nj)
        else:
            digits = mech.propose(self.agent_rng(i), nj, settings.proposals)
        proposals = (digits * self.step).tolist()
        imi.state = tuple(self.state[i, :nj].tolist())
        action, errors = imi.step(p, proposals, explore=explore)
        return list(action), errors
