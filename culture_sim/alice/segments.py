"""Granularity: keys made of segments of model actions, answered by sequences (App. B, §7.5).

With ``alice.granularity: {model: k, imitator: k', match: path | end}`` an imitator cuts each
exposure of its model into segments of ``k`` consecutive actions (a last, shorter segment keeps
what is left) and answers a segment of ``r`` actions with a sequence of ``r' = ceil(r k' / k)``
of its own actions. A key is the whole segment; a library entry holds sequences; the
generating mechanism proposes sequences.

**Comparing a sequence with a segment.** The two are compared at *aligned points*: model point
``v`` (after ``v`` of its ``r`` actions) with imitator point ``u_v = ceil(v r' / r)``; ``path``
uses every ``v = 1 .. r``, ``end`` only ``v = r`` (Chessworld's end-point level). Between two
aligned points each side did a sub-sequence; it is compared as one composite action, exactly as
the history mechanism compares its window::

    e_v = wa * mu_action(Lm, sum of model actions; Li, sum of imitator actions)
        + ws * mu_state(Lm, model state at v; Li, imitator state at u_v)
        + we * mu_effect(model displacement, imitator displacement)

(sums of actions taken mod 360 and posed as states, footnote 10; displacements are sums of the
per-action effects). The sequence's error is the mean of ``e_v`` over the aligned points. With
``k = k' = 1`` this is the single-action error ``e(A)``.

**Time.** The imitator needs the whole segment before it can look it up, so its exposure
windows start ``k - 1`` ticks later than with single actions (``k`` ticks after its model's);
at window offsets ``0, k, 2k, ...`` it reads its model's last actions, decides, and plays the
chosen sequence over the segment's ``r`` ticks: at segment tick ``v`` (0-based) it executes its
actions ``ceil(v r' / r) .. ceil((v + 1) r' / r) - 1``. With ``k' > k`` a tick can hold several
imitator actions (the arm moves faster than the model; the per-tick table records their sum),
with ``k' < k`` some ticks hold none (the arm waits). Windows stay ``T`` ticks long, so
exposures, ticks and the per-tick table count time in the model's ticks. Every tick of a
segment records the segment's error, so an exposure's mean error weights segments by length.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .library import (
    CorrespondenceLibrary,
    Key,
    Percept,
    corresponded_distance,
    effect_distance,
    pose,
    posed_distance,
)

__all__ = [
    "Segment",
    "SegmentLibrary",
    "aligned_points",
    "answer_length",
    "composite_terms",
    "sequence_error",
    "sequence_sums",
    "spread",
]


@dataclass(frozen=True)
class Segment:
    """Consecutive percepts of one model, oldest first (``lengths``: the model's embodiment)."""

    percepts: tuple[Percept, ...]

    @property
    def lengths(self) -> tuple[float, ...]:
        """The model's segment lengths."""
        return self.percepts[0].lengths


def answer_length(r: int, model: int, imitator: int) -> int:
    """``r' = ceil(r k' / k)``: imitator actions answering ``r`` model actions."""
    return -(-r * imitator // model)


def aligned_points(r: int, r2: int, match: str) -> list[tuple[int, int]]:
    """``(v, u_v)`` for ``v = 1 .. r`` (``path``) or ``(r, r')`` alone (``end``)."""
    if match == "end":
        return [(r, r2)]
    return [(v, -(-v * r2 // r)) for v in range(1, r + 1)]


def spread(sequence, r: int) -> list[list]:
    """The sequence's actions executed at each of the segment's ``r`` ticks."""
    r2 = len(sequence)
    return [list(sequence[-(-v * r2 // r) : -(-(v + 1) * r2 // r)]) for v in range(r)]


def composite_terms(m_pose, m_disp, o_pose, o_disp, corr):
    """``(mu_action, mu_effect)`` of two composite actions (posed sums) and displacements."""
    if corr is None:
        return posed_distance(m_pose, o_pose), effect_distance(m_disp, o_disp)
    rows, reflect = corr
    if reflect:
        m_disp = (m_disp[0], -m_disp[1])
    return corresponded_distance(m_pose, o_pose, rows, reflect), effect_distance(m_disp, o_disp)


def sequence_error(seg: Segment, lengths, state, sequence, weights, match, corr, cos, sin, step):
    """Mean weighted error of ``sequence`` against ``seg`` at the aligned points.

    Returns:
        ``(error, error_action, error_state, error_effect)``, each a mean over the points.
    """
    wa, ws, we = weights
    r, r2 = len(seg.percepts), len(sequence)
    n_m, n_i = len(seg.lengths), len(lengths)
    st = list(state)
    tip = pose(lengths, st, cos, sin, step)[-1]
    total = [0.0, 0.0, 0.0, 0.0]
    v0, u0 = 0, 0
    points = aligned_points(r, r2, match)
    for v, u in points:
        m_act, mx, my = [0] * n_m, 0.0, 0.0
        for p in seg.percepts[v0:v]:
            for q in range(n_m):
                m_act[q] += p.action[q]
            mx, my = mx + p.effect[0], my + p.effect[1]
        o_act, ox, oy = [0] * n_i, 0.0, 0.0
        for a in sequence[u0:u]:
            st = [(s + x) % 360 for s, x in zip(st, a, strict=True)]
            new_tip = pose(lengths, st, cos, sin, step)[-1]
            for q in range(n_i):
                o_act[q] += a[q]
            ox, oy = ox + (new_tip[0] - tip[0]), oy + (new_tip[1] - tip[1])
            tip = new_tip
        ea, ee = composite_terms(
            pose(seg.lengths, [a % 360 for a in m_act], cos, sin, step),
            (mx, my),
            pose(lengths, [a % 360 for a in o_act], cos, sin, step),
            (ox, oy),
            corr,
        )
        o_pose = pose(lengths, st, cos, sin, step)
        m_pose = seg.percepts[v - 1].state_pose
        if corr is None:
            es = posed_distance(m_pose, o_pose)
        else:
            es = corresponded_distance(m_pose, o_pose, corr[0], corr[1])
        for c, x in enumerate((wa * ea + ws * es + we * ee, ea, es, ee)):
            total[c] = total[c] + x
        v0, u0 = v, u
    return tuple(x / len(points) for x in total)


def sequence_sums(lengths, state, sequence, cos, sin, step):
    """What a sequence does as a whole, for the history window over segments.

    Returns:
        ``(summed action, displacement, pose after)``: the actions summed joint by joint (not
        reduced), the sum of the per-action tip displacements (oldest first, from 0.0) and
        the arm posed in its final state.
    """
    st = list(state)
    total = [0] * len(lengths)
    last = pose(lengths, st, cos, sin, step)
    dx, dy = 0.0, 0.0
    for a in sequence:
        st = [(s + x) % 360 for s, x in zip(st, a, strict=True)]
        now = pose(lengths, st, cos, sin, step)
        for q in range(len(lengths)):
            total[q] += a[q]
        dx, dy = dx + (now[-1][0] - last[-1][0]), dy + (now[-1][1] - last[-1][1])
        last = now
    return total, (dx, dy), last


def segment_sums(seg: Segment):
    """``(summed action, displacement)`` of a model segment (displacement: effects summed)."""
    total = [0] * len(seg.lengths)
    dx, dy = 0.0, 0.0
    for p in seg.percepts:
        for q in range(len(total)):
            total[q] += p.action[q]
        dx, dy = dx + p.effect[0], dy + p.effect[1]
    return total, (dx, dy)


class SegmentLibrary(CorrespondenceLibrary):
    """A correspondence library whose keys are :class:`Segment` s and entries sequences.

    Exact matching needs the same number of actions and every percept to match; the loose
    distance is the mean of the percepts' distances (segments of different lengths never
    match).
    """

    def distance(self, p: Segment, k: Segment) -> float:  # type: ignore[override]
        """Mean per-percept distance ``D``; ``inf`` for segments of different lengths."""
        if len(p.percepts) != len(k.percepts):
            return math.inf
        d = 0.0
        for a, b in zip(p.percepts, k.percepts, strict=True):
            d = d + super().distance(a, b)
        return d / len(p.percepts)

    def _exact(self, p: Segment, k: Key, own_state) -> bool:  # type: ignore[override]
        q = k.percept
        return len(q.percepts) == len(p.percepts) and all(
            super(SegmentLibrary, self)._exact(a, Key(b, k.own_state, k.own_pose), own_state)
            for a, b in zip(p.percepts, q.percepts, strict=True)
        )
