"""One ALICE imitator and its imitation step (§6.3, Fig. 1; docs/alice.md §5).

The step, for a percept ``p`` of the model (action ``Am``, state after ``Sm``, effect ``Em``):

1. look the key up in the correspondence library (exact or loose, with or without the own
   state);
2. take the candidate actions: the entry's actions (if a key matched) then the proposals of
   the generating mechanism;
3. score each with the metric on its *predicted* results::

       e(A) = wa * mu_action(Lm, Am; Li, A)
            + ws * mu_state(Lm, Sm; Li, (Si + A) mod 360)
            + we * mu_effect(Em, tip(Si + A) - tip(Si))

4. execute the best (ties: library actions first, then earlier proposals); a winning new
   proposal is appended to the entry, or starts a new entry when no key matched.

This is the readable reference: plain Python, one agent at a time. The compiled engine does
the same arithmetic on arrays and is tested against it.
"""

from __future__ import annotations

import math

from ..rabit.arm import angle_table
from .library import (
    CorrespondenceLibrary,
    Key,
    Percept,
    corresponded_distance,
    correspondence_rows,
    effect_distance,
    pose,
    posed_distance,
)
from .segments import (
    Segment,
    SegmentLibrary,
    composite_terms,
    segment_sums,
    sequence_error,
    sequence_sums,
)
from .settings import AliceSettings

__all__ = ["Imitator", "make_percept", "evaluate"]


def make_percept(lengths, action, state, effect, spans, cos, sin, step) -> Percept:
    """Build a percept of a model, posing its action and state once."""
    lengths = tuple(float(x) for x in lengths)
    action = tuple(int(a) for a in action)
    state = tuple(int(s) for s in state)
    return Percept(
        lengths,
        action,
        state,
        (float(effect[0]), float(effect[1])),
        pose(lengths, action, cos, sin, step),
        pose(lengths, state, cos, sin, step),
        tuple(float(s) for s in spans),
    )


def evaluate(p: Percept, lengths, state, action, own_tip, cos, sin, step, corr=None):
    """Unweighted ``(mu_action, mu_state, mu_effect)`` of ``action`` against percept ``p``.

    Args:
        p: The model's percept.
        lengths: The imitator's segment lengths.
        state: The imitator's current state.
        action: Candidate action (degrees).
        own_tip: The imitator's tip in ``state``.
        cos: Cosine table of the step.
        sin: Sine table of the step.
        step: Angle step in degrees.
        corr: ``(rows, reflect)`` of a correspondence other than the clamp
            (:func:`~culture_sim.alice.library.correspondence_rows`), or ``None``.
    """
    after = [(s + a) % 360 for s, a in zip(state, action, strict=True)]
    after_pose = pose(lengths, after, cos, sin, step)
    tip = after_pose[-1]
    effect = (tip[0] - own_tip[0], tip[1] - own_tip[1])
    action_pose = pose(lengths, action, cos, sin, step)
    if corr is None:
        return (
            posed_distance(p.action_pose, action_pose),
            posed_distance(p.state_pose, after_pose),
            effect_distance(p.effect, effect),
        )
    rows, reflect = corr
    return (
        corresponded_distance(p.action_pose, action_pose, rows, reflect),
        corresponded_distance(p.state_pose, after_pose, rows, reflect),
        effect_distance(mirrored(p.effect, reflect), effect),
    )


def mirrored(effect, reflect: bool):
    """The model's effect as the correspondence sees it (mirrored in the x axis or not)."""
    return (effect[0], -effect[1]) if reflect else effect


def _keep(lib, key, choice, state, own_pose, entry, new: bool) -> None:
    """An exploring decision's library update (single actions and segments alike).

    ``key`` is added with ``choice`` when no entry matched; otherwise ``choice`` is appended
    to the entry when it is a new proposal the entry does not hold yet.
    """
    if entry is None:
        lib.add(key, choice, state, own_pose)
    elif new and choice not in lib.actions[entry]:
        lib.actions[entry].append(choice)


class Imitator:
    """An ALICE imitator: settings, plus learned state (library, embodiment, pose).

    Args:
        settings: The experimenter's choices.
        lengths: Initial segment lengths.
        step: Angle step in degrees.
    """

    def __init__(self, settings: AliceSettings, lengths, step: int = 10):
        self.settings = settings
        self.step_deg = step
        self.cos, self.sin = angle_table(step)
        w = settings.metric
        self.weights = (w.action, w.state, w.effect)
        kind = CorrespondenceLibrary if settings.granularity.is_default else SegmentLibrary
        self.library = kind(self.weights, settings.looseness, settings.proprioception)
        self._corr_rows: dict[tuple[int, int], tuple] = {}
        #: The history mechanism's memory: ``(model lengths, model action, model effect,
        #: own action, own effect)`` of the last ``history`` ticks, oldest first.
        self.past: list[tuple] = []
        self.set_lengths(lengths)
        self.reset()

    def correspondence_for(self, n_model: int):
        """``(rows, reflect)`` against a model of ``n_model`` joints, ``None`` for the clamp."""
        corr = self.settings.correspondence
        if corr.is_clamp:
            return None
        key = (len(self.lengths), n_model)
        if key not in self._corr_rows:
            self._corr_rows[key] = (correspondence_rows(corr, *key), corr.reflect)
        return self._corr_rows[key]

    def set_lengths(self, lengths) -> None:
        """Change the embodiment (the library is kept, §7.4)."""
        self.lengths = tuple(float(x) for x in lengths)
        self.past = []  # past effects were made with the old lengths
        straight = [0] * len(self.lengths)
        turned = [180] + [0] * (len(self.lengths) - 1)
        self.own_span = posed_distance(
            pose(self.lengths, straight, self.cos, self.sin, self.step_deg),
            pose(self.lengths, turned, self.cos, self.sin, self.step_deg),
        )
        # The own-state distance poses both states with the current lengths (docs/alice.md §4:
        # mu_state(Li, Si; Li, k_own)), so keys' own poses follow an embodiment change.
        keys = self.library.keys
        for n, k in enumerate(keys):
            if k.own_state is not None:
                keys[n] = Key(
                    k.percept,
                    k.own_state,
                    pose(self.lengths, k.own_state, self.cos, self.sin, self.step_deg),
                )

    def reset(self) -> None:
        """Back to the outstretched initial state (synchronisation); the history restarts."""
        self.state = tuple([0] * len(self.lengths))
        self.past = []

    def learn_known(self, actions, spans) -> None:
        """Start the library knowing a behaviour, as if learned from an arm of this embodiment.

        The arm is taken to have watched a model of its own lengths perform ``actions`` from
        the outstretched state, following it from outstretched itself, and to have stored
        its own action, the model's, at every step: the percept of the model's action (the
        model's state after it, its effect; ``spans`` are this embodiment's) is looked up
        under the arm's own matching (exact or loose, with its own state at that step when
        proprioceptive), and the action starts a new entry when no key matches, else is
        appended to the matched entry unless it holds it already. The watching is repeated
        until it changes nothing (with exact matching one time; with loose matching a key
        made later can be nearer to an earlier percept than the key that took its action),
        so that the entry every step's percept finds holds that step's action. With a
        granularity (``model == imitator`` only) the behaviour is cut into segments of
        ``model`` actions from its start, each answered by its own actions. Nothing else
        changes: the arm stays outstretched and the history memory stays empty.

        Args:
            actions: ``(T, n)`` actions in degrees of this arm's joints.
            spans: ``(span_action, span_state, span_effect)`` of this embodiment.
        """
        g = self.settings.granularity
        if g.model != g.imitator:
            raise ValueError(
                "a known behaviour needs granularity model == imitator "
                f"(got {g.model} and {g.imitator})"
            )
        steps = list(self._watched(actions, spans))
        decisions = []  # (key, own state, own pose, answer)
        for s0 in range(0, len(steps), g.model):
            part = steps[s0 : s0 + g.model]
            p, st, _ = part[0]
            answer = tuple(a for _, _, a in part)
            if g.is_default:
                answer = answer[0]
            else:
                p = Segment(tuple(q for q, _, _ in part))
            own_pose = None
            if self.settings.proprioception:
                own_pose = pose(self.lengths, st, self.cos, self.sin, self.step_deg)
            decisions.append((p, st, own_pose, answer))
        lib, held = self.library, None
        while held != (len(lib), lib.n_actions):
            held = (len(lib), lib.n_actions)
            for p, st, own_pose, answer in decisions:
                entry = lib.lookup(p, st, own_pose, self.own_span)
                _keep(lib, p, answer, st, own_pose, entry, True)

    def _watched(self, actions, spans):
        """``(percept, own state before, action)`` of each step of this arm doing ``actions``."""
        st = tuple([0] * len(self.lengths))
        for a in actions:
            a = tuple(int(x) for x in a)
            after = tuple((s + x) % 360 for s, x in zip(st, a, strict=True))
            before = pose(self.lengths, st, self.cos, self.sin, self.step_deg)[-1]
            tip = pose(self.lengths, after, self.cos, self.sin, self.step_deg)[-1]
            effect = (tip[0] - before[0], tip[1] - before[1])
            p = make_percept(
                self.lengths, a, after, effect, spans, self.cos, self.sin, self.step_deg
            )
            yield p, st, a
            st = after

    def tip(self) -> tuple[float, float]:
        """Current tip position."""
        return pose(self.lengths, self.state, self.cos, self.sin, self.step_deg)[-1]

    def step(self, p: Percept, proposals, explore: bool = True):
        """One imitation step against percept ``p``.

        Args:
            p: The model's percept this tick.
            proposals: Candidate actions from the generating mechanism (degrees), in order.
            explore: ``False`` for a demonstration exposure: library actions only, nearest
                key whatever the threshold, nothing learned.

        Returns:
            ``(action, (error, error_action, error_state, error_effect))`` of the executed
            action.
        """
        lib, st, own_tip = self.library, self.state, self.tip()
        own_pose = None
        if self.settings.proprioception:
            own_pose = pose(self.lengths, st, self.cos, self.sin, self.step_deg)
        entry = lib.lookup(p, st, own_pose, self.own_span, nearest=not explore)
        candidates = list(lib.actions[entry]) if entry is not None else []
        n_known = len(candidates)
        if explore or not candidates:
            candidates.extend(tuple(int(a) for a in prop) for prop in proposals)
        wa, ws, we = self.weights
        corr = self.correspondence_for(len(p.lengths))
        window = self._window(p)
        best, best_score, best_e, best_parts = -1, math.inf, math.inf, None
        for i, a in enumerate(candidates):
            parts = evaluate(
                p, self.lengths, st, a, own_tip, self.cos, self.sin, self.step_deg, corr
            )
            e = wa * parts[0] + ws * parts[1] + we * parts[2]
            score = e
            if window is not None:
                ha, he = self._window_terms(window, a, own_tip, st, corr)
                score = e + (wa * ha + ws * parts[1] + we * he)
            if score < best_score:
                best, best_score, best_e, best_parts = i, score, e, parts
        action = candidates[best]
        if explore:
            _keep(lib, p, action, st, own_pose, entry, best >= n_known)
        self.state = tuple((s + a) % 360 for s, a in zip(st, action, strict=True))
        if self.settings.history:
            tip = self.tip()
            own_effect = (tip[0] - own_tip[0], tip[1] - own_tip[1])
            self.past.append((p.lengths, p.action, p.effect, action, own_effect))
            del self.past[: -self.settings.history]
        return action, (best_e, *best_parts)

    # --- the history mechanism (note 6; Chessworld) --------------------------------------
    def _window(self, p: Percept):
        """The model's last ``h + 1`` percepts as one composite action, or ``None``.

        Returns ``(model pose of the summed actions, model displacement, own summed actions,
        own displacement so far)`` over the remembered ticks (oldest first) plus ``p``. The
        memory restarts at a reset and when the model's embodiment differs from the one
        remembered.
        """
        if not self.past:
            return None
        if self.past[-1][0] != p.lengths:
            self.past = []
            return None
        n_m, n_i = len(p.lengths), len(self.lengths)
        m_act, o_act = list(p.action), [0] * n_i
        mx, my, ox, oy = 0.0, 0.0, 0.0, 0.0
        for _, ma, me, oa, oe in self.past:
            for q in range(n_m):
                m_act[q] += ma[q]
            for q in range(n_i):
                o_act[q] += oa[q]
            mx, my = mx + me[0], my + me[1]
            ox, oy = ox + oe[0], oy + oe[1]
        mx, my = mx + p.effect[0], my + p.effect[1]
        m_pose = pose(p.lengths, [a % 360 for a in m_act], self.cos, self.sin, self.step_deg)
        return m_pose, (mx, my), o_act, (ox, oy)

    def _window_terms(self, window, action, own_tip, state, corr):
        """``(mu_action, mu_effect)`` of the window closed by candidate ``action``."""
        m_pose, m_eff, o_act, (ox, oy) = window
        total = [(o + a) % 360 for o, a in zip(o_act, action, strict=True)]
        o_pose = pose(self.lengths, total, self.cos, self.sin, self.step_deg)
        after = [(s + a) % 360 for s, a in zip(state, action, strict=True)]
        tip = pose(self.lengths, after, self.cos, self.sin, self.step_deg)[-1]
        o_eff = (ox + (tip[0] - own_tip[0]), oy + (tip[1] - own_tip[1]))
        return composite_terms(m_pose, m_eff, o_pose, o_eff, corr)

    # --- granularity (App. B): segments and sequences ------------------------------------
    def step_segment(self, seg: Segment, proposals, explore: bool = True):
        """One imitation step against a segment of model percepts (see :mod:`.segments`).

        Args:
            seg: The model's last segment.
            proposals: Candidate sequences from the generating mechanism (each a list of
                actions in degrees, ``answer_length`` long), in order.
            explore: As in :meth:`step`.

        Returns:
            ``(sequence, (error, error_action, error_state, error_effect))`` of the chosen
            sequence; the arm's state is *not* changed (the engine plays the sequence).
        """
        lib, st = self.library, self.state
        own_pose = None
        if self.settings.proprioception:
            own_pose = pose(self.lengths, st, self.cos, self.sin, self.step_deg)
        entry = lib.lookup(seg, st, own_pose, self.own_span, nearest=not explore)
        candidates = list(lib.actions[entry]) if entry is not None else []
        n_known = len(candidates)
        if explore or not candidates:
            candidates.extend(tuple(tuple(int(x) for x in a) for a in prop) for prop in proposals)
        corr = self.correspondence_for(len(seg.lengths))
        match = self.settings.granularity.match
        m_sum, m_disp = segment_sums(seg)
        window = self._segment_window(seg, m_sum, m_disp)
        wa, ws, we = self.weights
        best, best_score, best_errors, best_sums = -1, math.inf, (math.inf,), None
        for i, seq in enumerate(candidates):
            errors = sequence_error(
                seg, self.lengths, st, seq, self.weights, match, corr, self.cos, self.sin,
                self.step_deg,
            )  # fmt: skip
            score, sums = errors[0], None
            if window is not None or self.settings.history:
                sums = sequence_sums(self.lengths, st, seq, self.cos, self.sin, self.step_deg)
            if window is not None:
                ha, hs, he = self._segment_window_terms(window, seg, sums, corr)
                score = errors[0] + (wa * ha + ws * hs + we * he)
            if score < best_score:
                best, best_score, best_errors, best_sums = i, score, errors, sums
        sequence = candidates[best]
        if explore:
            _keep(lib, seg, sequence, st, own_pose, entry, best >= n_known)
        if self.settings.history:
            o_sum, o_disp, _ = best_sums
            self.past.append((seg.lengths, m_sum, m_disp, o_sum, o_disp))
            del self.past[: -self.settings.history]
        return sequence, best_errors

    def _segment_window(self, seg: Segment, m_sum, m_disp):
        """The history window over segments: the last ``h`` segments plus this one.

        As :meth:`_window` with segments for ticks: ``(model pose of the summed actions,
        model displacement, own summed actions, own displacement so far)``, or ``None``.
        """
        if not self.past:
            return None
        if self.past[-1][0] != seg.lengths:
            self.past = []
            return None
        m_act, o_act = list(m_sum), [0] * len(self.lengths)
        mx, my, ox, oy = 0.0, 0.0, 0.0, 0.0
        for _, ma, me, oa, oe in self.past:
            for q in range(len(m_act)):
                m_act[q] += ma[q]
            for q in range(len(o_act)):
                o_act[q] += oa[q]
            mx, my = mx + me[0], my + me[1]
            ox, oy = ox + oe[0], oy + oe[1]
        mx, my = mx + m_disp[0], my + m_disp[1]
        m_pose = pose(seg.lengths, [a % 360 for a in m_act], self.cos, self.sin, self.step_deg)
        return m_pose, (mx, my), o_act, (ox, oy)

    def _segment_window_terms(self, window, seg: Segment, sums, corr):
        """``(mu_action, mu_state, mu_effect)`` of the window closed by a candidate sequence.

        The state term compares the two end states (the model's after the segment, the arm's
        after the sequence).
        """
        m_pose, m_eff, o_act, (ox, oy) = window
        c_sum, (dx, dy), after = sums
        total = [(o + a) % 360 for o, a in zip(o_act, c_sum, strict=True)]
        o_pose = pose(self.lengths, total, self.cos, self.sin, self.step_deg)
        ha, he = composite_terms(m_pose, m_eff, o_pose, (ox + dx, oy + dy), corr)
        end = seg.percepts[-1].state_pose
        if corr is None:
            return ha, posed_distance(end, after), he
        return ha, corresponded_distance(end, after, corr[0], corr[1]), he
