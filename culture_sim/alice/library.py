"""The correspondence library: keys built from percepts, each with the actions learned for it.

A *percept* is what an imitator sees of its model at one tick (§6.3): the model's action, its
state before and after, its effect, and its embodiment. A *key* keeps the components whose
metric weight is non-zero, plus the imitator's own state when proprioceptive matching is on
(§7.3). Lookup is exact (``looseness == 0``) or loose (docs/alice.md §4):

    D(p, k) = sum_c w_c * mu_c(p_c, k_c) / span_c   and a key matches when D <= looseness.

Everything here is plain Python over floats posed through one cosine/sine table: it is the
readable reference that the compiled engine (:mod:`culture_sim.engine.fast`) must equal bit
for bit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..rabit.correspondence import correspondence_matrix, corresponding_joints

__all__ = [
    "Percept",
    "Key",
    "CorrespondenceLibrary",
    "Pose",
    "pose",
    "posed_distance",
    "EFFECT_TOLERANCE",
    "Rows",
    "correspondence_rows",
    "corresponded_distance",
]

#: Effects of an exact match may differ by this much (floating-point noise).
EFFECT_TOLERANCE = 1e-9

Pose = list[tuple[float, float]]


def pose(lengths: tuple[float, ...], state, cos: list[float], sin: list[float], step: int) -> Pose:
    """Joint end positions of an arm posed in ``state`` (App. A eq. 1), through the table."""
    n_angles = len(cos)
    k, x, y, out = 0, 0.0, 0.0, []
    for length, s in zip(lengths, state, strict=True):
        k = (k + s // step) % n_angles
        x = x + length * cos[k]
        y = y + length * sin[k]
        out.append((x, y))
    return out


def posed_distance(pa: Pose, pb: Pose) -> float:
    """Mean distance between corresponding joint ends of two posed arms (App. A eqs. 2-3)."""
    if len(pa) == len(pb):
        pairs = zip(pa, pb, strict=True)
        n = len(pa)
    else:
        ia, ib = corresponding_joints(len(pa), len(pb))
        pairs = ((pa[i], pb[j]) for i, j in zip(ia.tolist(), ib.tolist(), strict=True))
        n = len(ia)
    total = 0.0
    for (xa, ya), (xb, yb) in pairs:
        dx, dy = xa - xb, ya - yb
        total = total + math.sqrt(dx * dx + dy * dy)
    return total / n


#: The compared imitator joints, each with its ``(model joint, weight)`` terms (non-zero only).
Rows = list[tuple[int, list[tuple[int, float]]]]


def correspondence_rows(corr, n_imitator: int, n_model: int) -> Rows:
    """The non-zero entries of the row-normalised correspondence matrix, row by row."""
    w = correspondence_matrix(corr, n_imitator, n_model)
    out = []
    for i in range(n_imitator):
        terms = [(j, float(w[i, j])) for j in range(n_model) if w[i, j] != 0.0]
        if terms:
            out.append((i, terms))
    return out


def corresponded_distance(pm: Pose, pi: Pose, rows: Rows, reflect: bool) -> float:
    """Mean distance of the compared imitator joint ends ``pi`` from their targets in ``pm``.

    ``target_i = sum_j w_ij pm_j`` (its y negated when ``reflect``); with one weight 1 per row
    this is :func:`posed_distance` over those pairs, to the bit.
    """
    total = 0.0
    for i, terms in rows:
        tx, ty = 0.0, 0.0
        for j, w in terms:
            tx = tx + w * pm[j][0]
            ty = ty + w * pm[j][1]
        if reflect:
            ty = -ty
        dx, dy = tx - pi[i][0], ty - pi[i][1]
        total = total + math.sqrt(dx * dx + dy * dy)
    return total / len(rows)


def effect_distance(ea: tuple[float, float], eb: tuple[float, float]) -> float:
    """``|Ea - Eb|`` computed as the engines compute it."""
    dx, dy = ea[0] - eb[0], ea[1] - eb[1]
    return math.sqrt(dx * dx + dy * dy)


@dataclass(frozen=True)
class Percept:
    """What an imitator perceives of its model at one tick.

    Attributes:
        lengths: The model's embodiment.
        action: The model's last action (degrees).
        state: The model's state after that action.
        effect: The model's tip displacement.
        action_pose: Joint ends of the model posed at ``action`` (for the action metric).
        state_pose: Joint ends of the model posed at ``state``.
        spans: ``(span_action, span_state, span_effect)`` on the model's embodiment.
    """

    lengths: tuple[float, ...]
    action: tuple[int, ...]
    state: tuple[int, ...]
    effect: tuple[float, float]
    action_pose: Pose
    state_pose: Pose
    spans: tuple[float, float, float]


@dataclass(frozen=True)
class Key:
    """A library key: the percept it was made from, and the imitator's own state if used."""

    percept: Percept
    own_state: tuple[int, ...] | None
    own_pose: Pose | None


class CorrespondenceLibrary:
    """Keys and, for each, the list of actions learned for it (no duplicates, in order).

    Args:
        weights: Normalised ``(w_action, w_state, w_effect)``.
        looseness: Matching threshold ``tau``; 0 means exact matching.
        proprioception: Whether keys hold the imitator's own state.
    """

    def __init__(self, weights: tuple[float, float, float], looseness: float, proprioception: bool):
        self.weights = weights
        self.looseness = looseness
        self.proprioception = proprioception
        self.keys: list[Key] = []
        self.actions: list[list[tuple[int, ...]]] = []

    def __len__(self) -> int:
        return len(self.keys)

    @property
    def n_actions(self) -> int:
        """Number of actions stored over all entries."""
        return sum(len(a) for a in self.actions)

    def distance(self, p: Percept, k: Percept) -> float:
        """Loose-matching distance ``D(p, k)``, normalised by the spans of ``p``'s model."""
        wa, ws, we = self.weights
        d = 0.0
        if wa > 0:
            d = d + wa * posed_distance(p.action_pose, k.action_pose) / p.spans[0]
        if ws > 0:
            d = d + ws * posed_distance(p.state_pose, k.state_pose) / p.spans[1]
        if we > 0:
            d = d + we * effect_distance(p.effect, k.effect) / p.spans[2]
        return d

    def _exact(self, p: Percept, k: Key, own_state) -> bool:
        q = k.percept
        wa, ws, we = self.weights
        return (
            q.lengths == p.lengths
            and (wa == 0 or q.action == p.action)
            and (ws == 0 or q.state == p.state)
            and (we == 0 or effect_distance(q.effect, p.effect) <= EFFECT_TOLERANCE)
            and (not self.proprioception or k.own_state == own_state)
        )

    def lookup(
        self,
        p: Percept,
        own_state=None,
        own_pose: Pose | None = None,
        own_span: float = 1.0,
        nearest: bool = False,
    ) -> int | None:
        """Index of the entry whose key matches ``p`` (and the own state), or ``None``.

        Args:
            p: The percept.
            own_state: The imitator's state (used with proprioception).
            own_pose: The imitator posed in ``own_state`` (loose proprioception).
            own_span: ``span_state`` of the imitator's own embodiment.
            nearest: Ignore the threshold and return the nearest key (exploration off).
        """
        if not nearest and self.looseness == 0:
            for i, k in enumerate(self.keys):
                if self._exact(p, k, own_state):
                    return i
            return None
        best, best_d = None, math.inf
        for i, k in enumerate(self.keys):
            if self.proprioception and not nearest:
                if posed_distance(own_pose, k.own_pose) / own_span > self.looseness:
                    continue
            d = self.distance(p, k.percept)
            if d < best_d and (nearest or d <= self.looseness):
                best, best_d = i, d
        return best

    def add(
        self, p: Percept, action: tuple[int, ...], own_state=None, own_pose: Pose | None = None
    ) -> int:
        """Create an entry keyed by ``p`` with ``action`` as its first action."""
        if self.proprioception:
            self.keys.append(Key(p, tuple(own_state), own_pose))
        else:
            self.keys.append(Key(p, None, None))
        self.actions.append([tuple(action)])
        return len(self.keys) - 1
