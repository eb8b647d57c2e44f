"""Whom each imitator attends to at a window start, what ideal learners copy, turnover.

:class:`Attention` draws each learner's model for its next window from the run's one random
stream: by edge weight (most runs, many agents at once from cumulative weights held per
edge), or by the rules of :mod:`culture_sim.model.transmission` (conformist, prestige,
success, payoff), which read what the models did in their last exposure
(:class:`~culture_sim.model.recorder.Latest`). Ideal learners are scripted with what they
attend to. :class:`Turnover` replaces imitators by naive newcomers.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..engine import EXPLOIT, SCRIPTED
from .graph import ObservationGraph
from .population import Controls, Population, Traditions
from .transmission import (
    NOISE_UNIFORMS,
    TurnoverSettings,
    choice_weights,
    copied_behaviour,
    turnover_victims,
)

__all__ = ["Attention", "Turnover", "prestige_values"]


def prestige_values(name: str, network: ObservationGraph, graph, ids: list[str]) -> np.ndarray:
    """Each agent's prestige: how many watch it, or a numeric node attribute ``name``.

    ``in_degree`` counts an arm's observers: its in-degree as the one attended to, which
    is its out-degree in the observation graph (``u -> v``: v observes u).
    """
    if name == "in_degree":
        values = network.observers().tolist()
    else:
        values = []
        for a in ids:
            v = graph.nodes[a].get(name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not v > 0:
                raise ValueError(
                    f"prestige {name!r}: node {a} needs a numeric attribute {name} > 0, got {v!r}"
                )
            values.append(v)
    return np.asarray(values, dtype=float)


class Attention:
    """The choice of models, and the ideal learners' copies.

    Args:
        pop: The arms.
        network: The observation graph's arrays.
        graph: The observation graph (read here once, for prestige attributes).
        traditions: The seeded traditions (classes of models that have not performed).
        recorder: What each agent did in its last exposure (``latest``, as the rules read
            it, and the last behaviours), written
            (:meth:`~culture_sim.model.recorder.Recorder.write_closed`) before it is read.
        ctl: The arrays the engine reads (ideal learners' scripts and modes are set here).
        rng: The run's random stream.
    """

    def __init__(
        self,
        pop: Population,
        network: ObservationGraph,
        graph,
        traditions: Traditions,
        recorder,
        ctl: Controls,
        rng,
    ):
        self.pop, self.network, self.traditions = pop, network, traditions
        self.latest, self.recorder, self.ctl, self.rng = recorder.latest, recorder, ctl, rng
        #: agents choosing by a rule other than edge weight
        self.biased = np.array(
            [not s.is_demonstrator and s.transmission.choice != "weight" for s in pop.specs],
            dtype=bool,
        )
        self.prestige: dict[str, np.ndarray] = {}
        for s in pop.specs:  # a missing prestige attribute fails before the run
            name = s.transmission.prestige
            if not s.is_demonstrator and s.transmission.choice == "prestige":
                if name not in self.prestige:
                    self.prestige[name] = prestige_values(name, network, graph, pop.ids)
        self.cumulative: np.ndarray | None = None  # per edge, made at the first choice
        self._valid_weights = True

    # --- by edge weight -------------------------------------------------------------------
    def choose_model(self, i: int) -> int:
        """The model agent ``i`` watches in its next window (one draw if it has several)."""
        if self.biased[i]:
            return int(self.choose_biased(np.array([i]))[0])
        models = self.network.models[i]
        if len(models) == 1:
            return int(models[0])
        w = self.network.weights[i]
        k = int(np.searchsorted(np.cumsum(w) / w.sum(), self.rng.random(), side="right"))
        return int(models[min(k, len(models) - 1)])

    def _cumulate(self) -> None:
        """Each edge's cumulative weight over its target's in-edges (``cumulative``)."""
        off, w = self.network.pred_off, self.network.pred_w
        deg = np.diff(off)
        self._valid_weights = bool(np.all(np.isfinite(w)) and np.all(w >= 0))
        self.cumulative = np.zeros(len(w))
        if np.all(w == 1.0):  # (k + 1) / deg: exactly what the cumulative sums give
            rank = np.arange(len(w)) - np.repeat(off[:-1], deg)
            of = np.repeat(deg, deg)
            self.cumulative[:] = np.where(of > 1, (rank + 1.0) / of, 0.0)
        else:  # by in-degree: numpy sums each row of a block as it sums the row alone
            for d in np.unique(deg[deg > 1]).tolist():
                at = off[:-1][deg == d, None] + np.arange(d)
                c = w[at]
                self.cumulative[at] = np.cumsum(c, axis=1) / c.sum(axis=1, keepdims=True)

    def choose_models(self, idx: np.ndarray) -> np.ndarray:
        """:meth:`choose_model` for ``idx`` in order: one draw per agent with several models.

        ``rng.random(k)`` gives the same numbers as ``k`` calls of ``rng.random()``, and
        ``searchsorted(c, u, side="right")`` on the non-decreasing cumulative weights ``c`` is
        the count of ``c <= u``.
        """
        if self.biased[idx].any():
            return self.choose_biased(idx)
        if self.cumulative is None:
            self._cumulate()
        if not self._valid_weights:
            return np.array([self.choose_model(int(i)) for i in idx], dtype=np.int64)
        net = self.network
        models, off = net.pred_src, net.pred_off
        deg, off = off[idx + 1] - off[idx], off[idx]
        out = (
            np.where(deg >= 1, models[np.minimum(off, len(models) - 1)], -1)
            if len(models)
            else np.full(len(idx), -1)
        )
        multi = deg > 1
        if multi.any():
            d, o = deg[multi], off[multi]
            u = self.rng.random(len(d))
            seg = np.repeat(np.arange(len(d)), d)
            pos = np.arange(int(d.sum())) - np.repeat(np.cumsum(d) - d, d)
            below = self.cumulative[o[seg] + pos] <= u[seg]
            k = np.bincount(seg, weights=below, minlength=len(d)).astype(np.int64)
            out[multi] = models[o + np.minimum(k, d - 1)]
        return out

    # --- by the other rules ---------------------------------------------------------------
    def classes_of(self, js: list[int]) -> np.ndarray:
        """Behaviour class of what each agent of ``js`` did in its last exposure.

        The tradition labels of the ``tradition`` column (:mod:`culture_sim.measures.traditions`);
        a demonstrator that has not performed yet counts with its seeded tradition, imitators
        with no exposure behind them form one class (they have only stood outstretched).
        """
        out = self.latest.code[js].copy()
        seed_code = self.traditions.seed_code
        for k, j in enumerate(js):
            if out[k] < 0 and j in seed_code:
                out[k] = seed_code[j]
        return out

    def _labels(self, idx: np.ndarray) -> tuple[np.ndarray | None, np.ndarray | None]:
        """The classes of the models of those of ``idx`` whose rule reads them.

        -1 for other agents; the second: the same with arms that never moved as not
        performed (``naive: ignore``).
        """
        specs = self.pop.specs
        labels = moved = None
        classed = [int(i) for i in idx if specs[i].transmission.reads_classes]
        if classed:
            js = sorted({j for i in classed for j in self.network.models[i].tolist()})
            labels = np.full(self.pop.n_agents, -1, dtype=np.int64)
            labels[js] = self.classes_of(js)
        if any(specs[i].transmission.naive == "ignore" for i in classed):
            moved = labels.copy()  # an arm that never moved has not performed either
            moved[self.latest.still] = -1
        return labels, moved

    def choose_biased(self, idx: np.ndarray) -> np.ndarray:
        """Model choice when some of ``idx`` use a rule other than ``weight``.

        One uniform of the run's stream per agent with several models, in agent order;
        what the rules read (classes, errors, prestige) is fixed before any draw, so the
        choice does not depend on the order of the agents.
        """
        idx = np.asarray(idx, dtype=np.int64)
        self.recorder.write_closed()  # the conformist rule reads the last tradition labels
        labels, moved = self._labels(idx)
        out = np.full(len(idx), -1, dtype=np.int64)
        multi, probs = [], []
        for k, i in enumerate(idx.tolist()):
            models = self.network.models[i]
            if len(models) == 1:
                out[k] = models[0]
            if len(models) <= 1:
                continue
            t, m = self.pop.specs[i].transmission, np.asarray(models)
            probs.append(
                choice_weights(
                    t,
                    self.network.weights[i],
                    labels=None
                    if labels is None
                    else (moved if t.naive == "ignore" else labels)[m],
                    prestige=self.prestige[t.prestige][m] if t.choice == "prestige" else None,
                    errors=self.latest.model_error[m],
                    payoffs=self._payoffs_of(t, labels[m]) if t.choice == "payoff" else None,
                )
            )
            multi.append(k)
        for k, p, u in zip(multi, probs, self.rng.random(len(multi)), strict=True):
            c = np.cumsum(p)
            pick = int(np.searchsorted(c / c[-1], u, side="right"))
            models = self.network.models[int(idx[k])]
            out[k] = models[min(pick, len(models) - 1)]
        return out

    def _payoffs_of(self, t, labels: np.ndarray) -> np.ndarray:
        """The payoff of each model's tradition (``default_payoff`` if it has not performed)."""
        names = self.traditions.labeller.names
        return np.array(
            [t.payoff_of(names[c]) if c >= 0 else t.default_payoff for c in labels.tolist()]
        )

    # --- ideal learners -------------------------------------------------------------------
    def shown_by(self, j: int, scripted_now: bool) -> tuple[tuple, np.ndarray]:
        """``(lengths, actions)`` of the behaviour arm ``j`` shows an ideal learner now.

        A scripted arm's script (``scripted_now``: it performs one in this stage); else what
        it did in its last exposure (nothing, outstretched, if that was a previous
        occupant's, before turnover), or its initial behaviour.
        """
        pop, ctl = self.pop, self.ctl
        s = pop.specs[j]
        lengths = pop.lengths_now(j)
        if s.is_demonstrator or scripted_now:
            return lengths, ctl.script[j]
        last = self.latest.exposure[j]
        if last >= 0 and last >= pop.birth[j]:
            return self.recorder.last_behaviours[s.id]
        if last < 0 and s.initial is not None:
            return s.lengths, s.initial
        return lengths, np.zeros((pop.T, len(lengths)), dtype=np.int64)

    def copy_attended(self, idx: np.ndarray, plan: dict) -> None:
        """Ideal learners among ``idx`` perform what they attend to (their own, exploiting).

        ``plan``: the stage's ``{agent: (mode, start, windows)}``.
        """
        pop = self.pop
        ideal = idx[pop.ideal[idx]]
        if not ideal.size:
            return
        self.recorder.write_closed()  # they read the last behaviours
        ctl = self.ctl
        for i in ideal.tolist():
            s = pop.specs[i]
            j = i if ctl.mode[i] == EXPLOIT else int(ctl.attend[i])
            _, actions = self.shown_by(j, plan.get(j, (None,))[0] == SCRIPTED)
            noise = s.transmission.noise
            u = self.rng.random((pop.T, NOISE_UNIFORMS)) if noise > 0 and j != i else None
            ctl.script[i] = copied_behaviour(
                actions,
                int(pop.n_joints[i]),
                pop.step,
                s.alice.correspondence,
                noise if u is not None else 0.0,
                u,
            )
            ctl.mode[i] = SCRIPTED


class Turnover:
    """Imitators replaced by naive learners every so many exposures (concurrent protocol).

    Who is replaced at an exposure, and the newcomers' lengths, are drawn once per exposure,
    when the first window of that exposure opens.
    """

    def __init__(self, settings: TurnoverSettings, pop: Population, rng):
        self.settings, self.pop, self.rng = settings, pop, rng
        self._victims: dict[int, tuple[np.ndarray, dict]] = {}

    def replace_due(self, idx: np.ndarray, es: np.ndarray, engine) -> None:
        """Replace those of ``idx`` (opening windows ``es``) that turnover picked for them."""
        pop = self.pop
        for e in sorted(set(np.asarray(es).tolist())):
            if e == 0 or e % self.settings.every or e >= pop.exposures:
                continue
            victims, lengths = self.victims_at(e)
            sel = idx[(es == e) & np.isin(idx, victims)]
            if sel.size == 0:
                continue
            pop.birth[sel] = e
            for i in sel.tolist():
                new = lengths.get(i)
                if new is not None and new != pop.lengths_now(i):
                    pop.lengths[i] = 0.0
                    pop.lengths[i, : len(new)] = new
                    pop.n_joints[i] = len(new)
                    pop.specs[i] = replace(pop.specs[i], lengths=new)
            engine.replace(sel)

    def victims_at(self, e: int) -> tuple[np.ndarray, dict]:
        """Who is replaced at exposure ``e`` and newcomers' lengths (drawn once per ``e``)."""
        if e not in self._victims:
            t, pop = self.settings, self.pop
            victims = turnover_victims(t, pop.imitators, pop.birth, self.rng)
            lengths = {}
            if t.embodiment == "population":
                shares = np.array([share for _, share in t.embodiments], dtype=float)
                cum = np.cumsum(shares) / shares.sum()
                for i, u in zip(victims.tolist(), self.rng.random(len(victims)), strict=True):
                    k = min(int(np.searchsorted(cum, u, side="right")), len(cum) - 1)
                    lengths[i] = tuple(float(x) for x in t.embodiments[k][0])
            self._victims[e] = (victims, lengths)
        return self._victims[e]
