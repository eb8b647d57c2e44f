"""Transmission biases, copy noise and population turnover (the cultural-evolution staples).

Model choice: at each exposure window an imitator with several in-neighbours attends to one
of them. :class:`TransmissionSettings` names the rule; :func:`choice_weights` gives, for one
imitator, the probability of attending to each of its models:

``weight``
    proportional to the edge weight (the original rule);
``uniform``
    every in-neighbour equally likely;
``conformist``
    the in-neighbours are grouped by the behaviour class of what they did in their last
    exposure; a class is picked with probability proportional to ``count ** conformity``,
    then a model in it by edge weight (``conformity`` 1 is unbiased, > 1 conformist, < 1
    anti-conformist);
``prestige``
    proportional to ``weight * prestige ** prestige_exponent``;
``success``
    proportional to ``weight * exp(-selectivity * error)``, ``error`` the model's mean error
    in its last exposure (0 for demonstrators);
``payoff``
    proportional to ``weight * payoff``, the payoff of the tradition the model performed in
    its last exposure (``payoffs`` by tradition label, ``default_payoff`` for the rest): a
    content bias.

Every rule is a product of factors, computed as a sum of logarithms when the product would
overflow or underflow, so that an extreme setting (``conformity: 700``, ``selectivity: 50``
with errors of 15-25) gives the extreme choice rather than a meaningless one.

``naive`` says what the rules that read behaviour classes (``conformist`` and ``payoff``) do
with arms that have not performed yet (no exposure behind them, no initial behaviour):
``count`` (the default) lets them form one class of their own, ``ignore`` leaves them out
while some other model has performed (the model also leaves out, there, the imitators whose
last exposure had no movement at all).

The two-stage conformist draw is one draw from the product distribution
``P(class) * weight / weight of the class``, so every rule costs one uniform of the run's
stream per imitator with several models, like ``weight``.

Copy noise (``noise``): each tick an imitator's executed action has, with that probability,
one joint (drawn at random) redrawn from the action alphabet ``{-step, 0, step}``
(:func:`~culture_sim.engine.contract.perturb`); the library keeps the action ALICE chose.

Turnover (:class:`TurnoverSettings`): at every ``every``-th exposure boundary some imitators
are replaced by naive learners (empty library, outstretched), chosen by
:func:`turnover_victims`.

Examples:
    >>> import numpy as np
    >>> t = TransmissionSettings(choice="conformist", conformity=2.0)
    >>> choice_weights(t, np.ones(3), labels=np.array([0, 0, 1])).round(3).tolist()
    [0.4, 0.4, 0.2]
    >>> choice_weights(TransmissionSettings(), np.array([1.0, 3.0])).tolist()
    [0.25, 0.75]
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..engine.contract import NOISE_UNIFORMS, perturb
from ..rabit.correspondence import Correspondence, correspondence_matrix

__all__ = [
    "CHOICES",
    "NAIVE",
    "TransmissionSettings",
    "TurnoverSettings",
    "choice_weights",
    "copied_behaviour",
    "perturb",
    "turnover_count",
    "turnover_victims",
    "NOISE_UNIFORMS",
]

#: The model-choice rules.
CHOICES = ("weight", "uniform", "conformist", "prestige", "success", "payoff")

#: What the class-reading rules do with arms that have not performed yet.
NAIVE = ("count", "ignore")


@dataclass(frozen=True)
class TransmissionSettings:
    """Whom an imitator attends to, and how faithfully it copies.

    Args:
        choice: One of :data:`CHOICES`.
        conformity: Conformist exponent ``D`` (> 0).
        prestige: ``in_degree`` or the name of a numeric node attribute of the graph.
        prestige_exponent: Exponent of prestige in the ``prestige`` rule.
        selectivity: ``success`` rule's sensitivity to the model's error (>= 0).
        noise: Per-tick probability that one joint of the executed action is redrawn.
        payoffs: ``payoff`` rule: the payoff of each tradition, by label (> 0), as a mapping
            or ``(label, payoff)`` pairs.
        default_payoff: Payoff of the traditions ``payoffs`` does not list (> 0).
        naive: One of :data:`NAIVE`.
    """

    choice: str = "weight"
    conformity: float = 1.0
    prestige: str = "in_degree"
    prestige_exponent: float = 1.0
    selectivity: float = 1.0
    noise: float = 0.0
    payoffs: tuple[tuple[str, float], ...] = ()
    default_payoff: float = 1.0
    naive: str = "count"

    def __post_init__(self):
        pairs = self.payoffs.items() if isinstance(self.payoffs, dict) else self.payoffs
        object.__setattr__(self, "payoffs", tuple((str(k), float(v)) for k, v in pairs))
        for label, v in self.payoffs:
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"payoff of {label} must be a finite number > 0, got {v}")
        if not (math.isfinite(self.default_payoff) and self.default_payoff > 0):
            raise ValueError(
                f"default_payoff must be a finite number > 0, got {self.default_payoff}"
            )
        if self.naive not in NAIVE:
            raise ValueError(f"naive must be one of {', '.join(NAIVE)}, got {self.naive!r}")
        if self.choice not in CHOICES:
            raise ValueError(f"choice must be one of {', '.join(CHOICES)}, got {self.choice!r}")
        if not (math.isfinite(self.conformity) and self.conformity > 0):
            raise ValueError(f"conformity must be > 0, got {self.conformity}")
        if not math.isfinite(self.prestige_exponent):
            raise ValueError(f"prestige_exponent must be finite, got {self.prestige_exponent}")
        if not (math.isfinite(self.selectivity) and self.selectivity >= 0):
            raise ValueError(f"selectivity must be >= 0, got {self.selectivity}")
        if not 0 <= self.noise <= 1:
            raise ValueError(f"noise must be in [0, 1], got {self.noise}")

    @property
    def is_default(self) -> bool:
        """Whether this is the original rule without noise (today's results)."""
        return self.choice == "weight" and self.noise == 0

    @property
    def reads_classes(self) -> bool:
        """Whether the rule reads the models' behaviour classes (tradition labels)."""
        return self.choice in ("conformist", "payoff")

    def payoff_of(self, label: str) -> float:
        """The payoff of tradition ``label``."""
        return dict(self.payoffs).get(label, self.default_payoff)


@dataclass(frozen=True)
class TurnoverSettings:
    """Replacement of imitators by naive learners.

    Args:
        every: Exposures between replacements (at boundaries ``every``, ``2 every``, ...).
        fraction: Share of the imitators replaced each time (in ``(0, 1]``), or
        count: how many (exactly one of the two).
        who: ``oldest`` (earliest arrival first, ties at random) or ``random``.
        embodiment: ``same`` (the node's embodiment) or ``population`` (drawn from
            ``embodiments`` by share).
        embodiments: ``((lengths, share), ...)`` a newcomer's embodiment is drawn from.
    """

    every: int
    fraction: float | None = None
    count: int | None = None
    who: str = "oldest"
    embodiment: str = "same"
    embodiments: tuple = ()

    def __post_init__(self):
        if int(self.every) != self.every or self.every < 1:
            raise ValueError(f"turnover every must be an integer >= 1, got {self.every}")
        if (self.fraction is None) == (self.count is None):
            raise ValueError("turnover needs exactly one of fraction and count")
        if self.fraction is not None and not 0 < self.fraction <= 1:
            raise ValueError(f"turnover fraction must be in (0, 1], got {self.fraction}")
        if self.count is not None and self.count < 1:
            raise ValueError(f"turnover count must be >= 1, got {self.count}")
        if self.who not in ("oldest", "random"):
            raise ValueError(f"turnover who must be oldest or random, got {self.who!r}")
        if self.embodiment not in ("same", "population"):
            raise ValueError(
                f"turnover embodiment must be same or population, got {self.embodiment!r}"
            )
        if self.embodiment == "population" and not self.embodiments:
            raise ValueError("turnover embodiment population needs the embodiments to draw from")


def choice_weights(
    settings: TransmissionSettings,
    weights: np.ndarray,
    labels: np.ndarray | None = None,
    prestige: np.ndarray | None = None,
    errors: np.ndarray | None = None,
    payoffs: np.ndarray | None = None,
) -> np.ndarray:
    """Probability of attending to each of one imitator's models (the readable definition).

    Args:
        settings: The imitator's rule.
        weights: Edge weights of its in-neighbours, in model order.
        labels: ``conformist`` and ``payoff``: each model's behaviour class in its last
            exposure (< 0: it has not performed yet).
        prestige: ``prestige``: each model's prestige (> 0).
        errors: ``success``: each model's mean error in its last exposure.
        payoffs: ``payoff``: the payoff of each model's tradition.

    Returns:
        Probabilities summing to 1, in model order.
    """
    w = np.asarray(weights, dtype=float)
    keep = None
    if settings.reads_classes and settings.naive == "ignore":
        performed = np.asarray(labels) >= 0
        if performed.any() and not performed.all():
            keep = performed
    if settings.choice == "conformist":
        return _conformist(settings.conformity, w, np.asarray(labels), keep)
    if settings.choice == "uniform":
        w = np.ones_like(w)
    with np.errstate(divide="ignore", over="ignore"):
        factor, log_factor = _model_factor(settings, prestige, errors, payoffs)
        if keep is not None:
            w = np.where(keep, w, 0.0)
        with np.errstate(over="ignore", invalid="ignore"):
            p = w * factor
        return _normalised(p, lambda: np.log(w) + log_factor)


def _model_factor(settings: TransmissionSettings, prestige, errors, payoffs) -> tuple:
    """``(factor, log factor)``: what the rule multiplies each model's edge weight by."""
    c = settings.choice
    if c in ("weight", "uniform"):
        return 1.0, 0.0
    if c == "prestige":
        v = np.asarray(prestige, dtype=float)
        return v**settings.prestige_exponent, settings.prestige_exponent * np.log(v)
    if c == "success":
        e = -settings.selectivity * np.asarray(errors, dtype=float)
        return np.exp(e), e
    v = np.asarray(payoffs, dtype=float)  # payoff
    return v, np.log(v)


def _conformist(
    conformity: float, w: np.ndarray, labels: np.ndarray, keep: np.ndarray | None
) -> np.ndarray:
    """``P(class) * weight / weight of the class``, ``P(class) ~ count ** conformity``."""
    if keep is not None:  # naive arms form no class and are never attended
        p = np.zeros_like(w)
        p[keep] = _conformist(conformity, w[keep], labels[keep], None)
        return p
    classes, inv, counts = np.unique(labels, return_inverse=True, return_counts=True)
    with np.errstate(over="ignore"):
        p_class = counts.astype(float) ** conformity
    p_class = _normalised(p_class, lambda: conformity * np.log(counts))
    w_class = np.bincount(inv, weights=w, minlength=len(classes))
    p = p_class[inv] * w / w_class[inv]
    return p / p.sum()


#: The smallest largest-factor at which the plain product keeps every ratio that can matter
#: to a draw (a factor below ``2**-60`` of the largest is never drawn): smaller ones, or an
#: overflow, are computed in log space.
_PLAIN_FLOOR = np.finfo(float).tiny * 2.0**60


def _normalised(p: np.ndarray, log_p) -> np.ndarray:
    """``p / p.sum()``, or from ``log_p()`` (logarithms) when ``p`` over- or underflowed.

    The plain quotient keeps the results of the rules as they were; the logarithms take
    over only where it is meaningless. With every factor zero (no model has any weight)
    every model is equally likely.
    """
    with np.errstate(over="ignore", invalid="ignore"):
        total = p.sum()
        top = p.max(initial=0.0)
    if math.isfinite(total) and top >= _PLAIN_FLOOR and np.all(np.isfinite(p)):
        return p / total
    with np.errstate(divide="ignore", invalid="ignore"):
        lp = np.asarray(log_p(), dtype=float)
    lp = np.where(np.isnan(lp), -np.inf, lp)
    m = lp.max(initial=-np.inf)
    if not math.isfinite(m):
        if m == np.inf:  # an infinite factor wins over every finite one
            q = (lp == np.inf).astype(float)
            return q / q.sum()
        return np.full(len(p), 1.0 / len(p))
    q = np.exp(lp - m)
    return q / q.sum()


def copied_behaviour(
    actions: np.ndarray,
    n_joints: int,
    step: int,
    correspondence: Correspondence | None = None,
    noise: float = 0.0,
    uniforms: np.ndarray | None = None,
) -> np.ndarray:
    """What an ideal learner of ``n_joints`` joints performs after watching ``actions``.

    The same actions on the same joint count. Onto another joint count, each tick's action
    goes through the correspondence matrix ``W_hat`` (imitator joints x model joints): joint
    ``i`` turns by ``sum_j W_hat[i, j] a_j`` rounded to the nearest of ``-step, 0, step``
    (half to even), negated with ``mirror``. With copy noise, tick ``t`` is then perturbed
    with ``uniforms[t]`` (:func:`perturb`, :data:`NOISE_UNIFORMS` per tick).

    Args:
        actions: ``(T, n_model)`` the model's actions in degrees.
        n_joints: The learner's joint count.
        step: Joint angle step in degrees.
        correspondence: The learner's correspondence (default ``clamp``).
        noise: Per-tick probability that one joint is redrawn.
        uniforms: ``(T, NOISE_UNIFORMS)`` with ``noise > 0``.

    Returns:
        ``(T, n_joints)`` int64 actions in degrees.

    Examples:
        >>> copied_behaviour(np.array([[10, -10, 0]]), 3, 10).tolist()
        [[10, -10, 0]]
        >>> copied_behaviour(np.array([[10, 10, -10]]), 2, 10).tolist()  # clamp: joints 2, 3
        [[10, -10]]
    """
    a = np.asarray(actions, dtype=np.int64)
    digits = a // step
    if a.shape[1] != n_joints:
        corr = Correspondence.of(correspondence)
        w = correspondence_matrix(corr, n_joints, a.shape[1])
        digits = np.clip(np.rint(digits @ w.T), -1, 1).astype(np.int64)
        if corr.reflect:
            digits = -digits
    if noise > 0:
        digits = np.stack([perturb(d, u, noise) for d, u in zip(digits, uniforms, strict=True)])
    return digits * step


def turnover_count(settings: TurnoverSettings, n_imitators: int) -> int:
    """How many imitators are replaced at each turnover (``fraction`` rounded half up, >= 1).

    Examples:
        >>> turnover_count(TurnoverSettings(every=1, fraction=0.1), 24)
        2
    """
    if settings.count is not None:
        return min(int(settings.count), n_imitators)
    return min(n_imitators, max(1, int(math.floor(settings.fraction * n_imitators + 0.5))))


def turnover_victims(
    settings: TurnoverSettings, imitators: np.ndarray, birth: np.ndarray, rng
) -> np.ndarray:
    """The imitators replaced now (sorted), drawn from the run's stream.

    ``oldest`` takes those with the earliest ``birth``, ties broken by one uniform each;
    ``random`` a uniform sample without replacement.
    """
    k = turnover_count(settings, len(imitators))
    u = rng.random(len(imitators))
    if settings.who == "oldest":
        order = np.lexsort((u, birth[imitators]))
    else:
        order = np.argsort(u, kind="stable")
    return np.sort(imitators[order[:k]])
