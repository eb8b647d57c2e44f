"""The NBDA model: the diffusions, their likelihoods (OADA, TADA), the fits and simulated data.

The likelihoods and their profile-likelihood intervals are described in
:mod:`culture_sim.inference.nbda`; :func:`fit` fits both models to pooled diffusions and
:func:`simulate` draws a diffusion from the model (for the tests and the docs).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import optimize, sparse, special, stats

__all__ = [
    "COLUMNS",
    "DROP_95",
    "Diffusion",
    "Events",
    "Fit",
    "events",
    "oada_loglik",
    "tada_loglik",
    "aicc",
    "fit",
    "simulate",
]

#: The columns of ``nbda.csv``, one row per model.
COLUMNS = (
    "model",
    "s",
    "s_low",
    "s_high",
    "lambda0",
    "log_likelihood",
    "aicc",
    "aicc_asocial",
    "n",
)
#: Half the 95 % quantile of chi-squared with one degree of freedom: the profile drop.
DROP_95 = float(stats.chi2.ppf(0.95, 1)) / 2
#: The grid of ``s`` (times the mean connection of those at risk) the profile is scanned on;
#: the last point stands for ``s = inf``.
_S_GRID = np.concatenate([[0.0], np.logspace(-3, 6, 46)])


@dataclass
class Diffusion:
    """One diffusion of a behaviour over a network.

    Attributes:
        individuals: Names, in the order of ``weights``' rows and columns.
        weights: ``weights[i, j] = a_ji``, the weight of the edge ``j -> i`` (``i`` observes
            ``j``); a sparse matrix.
        times: Time (or order) of acquisition of each individual: 0 knowledgeable from the
            start, ``inf`` never seen to acquire.
        end: The end of the observation (individuals never seen to acquire were naive until
            then).
        timed: ``False`` when ``times`` are an order only (no TADA).
        observed: The times of observation, when known (every exposure of a run); by default
            the recorded times and ``end``. TADA's intervals end at these times.
        ties: ``apart`` (the standard model): individuals recorded at the same time did not
            learn from each other, the rates of an interval are the network's at its start;
            ``together``: they count as knowledgeable to each other (and to everyone at
            risk) during the interval in which they acquired, as when all perform at once
            and watch each other's performance of that interval.
    """

    individuals: list[str]
    weights: sparse.csr_matrix
    times: np.ndarray
    end: float
    timed: bool = True
    observed: np.ndarray | None = None
    ties: str = "apart"


@dataclass
class Events:
    """The sufficient statistics of the likelihoods of one or more pooled diffusions.

    Attributes:
        c: The connection ``sum_j a_ji z_j`` of each acquisition event, at its interval's start.
        dt: The length of the interval of each acquisition event.
        interval: The interval of each acquisition event (sorted).
        at_risk: Per interval with an acquisition: how many were naive at its start.
        c_at_risk: Per interval with an acquisition: the sum of their connections.
        censored: ``(sum dt, sum c * dt)`` over every naive individual and interval in which
            it did not acquire (the survival term of TADA).
        timed: Whether every pooled diffusion has times (TADA can be fitted).
    """

    c: np.ndarray
    dt: np.ndarray
    interval: np.ndarray
    at_risk: np.ndarray
    c_at_risk: np.ndarray
    censored: tuple[float, float]
    timed: bool

    @property
    def n(self) -> int:
        """The number of acquisition events (the sample size of AICc)."""
        return len(self.c)

    @property
    def c_scale(self) -> float:
        """The mean connection of those at risk (the scale of ``s``)."""
        total = float(self.at_risk.sum())
        return float(self.c_at_risk.sum()) / total if total else 0.0


@dataclass
class Fit:
    """One fitted model.

    Attributes:
        model: ``oada`` or ``tada``.
        s: The maximum-likelihood social transmission rate (``inf``: no asocial acquisition
            detectable; ``nan``: nobody was ever connected to a knowledgeable individual).
        s_low, s_high: The profile-likelihood 95 % interval of ``s``.
        lambda0: The baseline rate at ``s`` (TADA; ``None`` for OADA).
        log_likelihood: At the maximum.
        aicc: Of the social model.
        aicc_asocial: Of the asocial model (``s = 0``).
        n: Acquisition events.
        log_likelihood_asocial: At the asocial maximum.
        social_rate: ``lambda0 * s``, the rate added per unit of connection (TADA).
        profile: ``(s values, profile log-likelihoods)`` around the estimate, for the figure.
    """

    model: str
    s: float
    s_low: float
    s_high: float
    lambda0: float | None
    log_likelihood: float
    aicc: float
    aicc_asocial: float
    n: int
    log_likelihood_asocial: float
    social_rate: float | None = None
    profile: tuple[np.ndarray, np.ndarray] | None = None

    def row(self) -> dict:
        """The ``nbda.csv`` fields."""
        return {k: getattr(self, k) for k in COLUMNS}


# --- the likelihoods --------------------------------------------------------------------------
def _intervals(d: Diffusion) -> np.ndarray:
    """The ends of the intervals the observation is cut into (acquisition times, then end)."""
    t = d.times[np.isfinite(d.times) & (d.times > 0)]
    if d.observed is not None:
        t = np.concatenate([t, d.observed])
    ends = np.unique(t)
    if d.timed and (len(ends) == 0 or d.end > ends[-1]):
        ends = np.append(ends, d.end)
    return ends


def _diffusion_events(d: Diffusion) -> dict:
    """The statistics of one diffusion (see :class:`Events`), its intervals numbered from 0."""
    by_column = sparse.csc_matrix(d.weights)
    order = np.argsort(d.times, kind="stable")
    t_sorted = d.times[order]
    connection = np.zeros(len(d.times))
    start = int(np.searchsorted(t_sorted, 0.0, side="right"))  # knowledgeable from the start
    if start:
        connection += np.asarray(by_column[:, order[:start]].sum(axis=1)).ravel()
    out = {"c": [], "dt": [], "interval": [], "at_risk": [], "c_at_risk": []}
    cens0 = cens1 = 0.0
    previous = 0.0
    for end in _intervals(d):
        stop = int(np.searchsorted(t_sorted, end, side="right"))
        risk, acquired = order[start:], order[start:stop]
        dt = end - previous
        if d.ties == "together" and len(acquired):  # known to the others from this interval
            connection += np.asarray(by_column[:, acquired].sum(axis=1)).ravel()
        c_risk, c_acq = float(connection[risk].sum()), connection[acquired]
        cens0 += (len(risk) - len(acquired)) * dt
        cens1 += (c_risk - float(c_acq.sum())) * dt
        if len(acquired):
            out["interval"].append(np.full(len(acquired), len(out["at_risk"])))
            out["c"].append(c_acq)
            out["dt"].append(np.full(len(acquired), dt))
            out["at_risk"].append(len(risk))
            out["c_at_risk"].append(c_risk)
            if d.ties != "together":
                connection += np.asarray(by_column[:, acquired].sum(axis=1)).ravel()
        start, previous = stop, end
    out["censored"] = (cens0, cens1)
    return out


def events(diffusions: list[Diffusion]) -> Events:
    """The pooled statistics of ``diffusions`` (their intervals numbered one after another)."""
    parts = [_diffusion_events(d) for d in diffusions]
    offsets = np.cumsum([0] + [len(p["at_risk"]) for p in parts])

    def joined(key, shift=False):
        arrays = [a + offsets[k] if shift else a for k, p in enumerate(parts) for a in p[key]]
        return np.concatenate(arrays) if arrays else np.zeros(0)

    return Events(
        c=joined("c"),
        dt=joined("dt"),
        interval=joined("interval", shift=True).astype(np.int64),
        at_risk=np.array([x for p in parts for x in p["at_risk"]], float),
        c_at_risk=np.array([x for p in parts for x in p["c_at_risk"]], float),
        censored=(sum(p["censored"][0] for p in parts), sum(p["censored"][1] for p in parts)),
        timed=all(d.timed for d in diffusions),
    )


def _efron_fractions(interval: np.ndarray) -> np.ndarray:
    """``r / d`` for the ``r``-th of the ``d`` events of each interval (``interval`` sorted)."""
    first = np.searchsorted(interval, interval, side="left")
    size = np.bincount(interval)[interval]
    return (np.arange(len(interval)) - first) / size


def oada_loglik(ev: Events, s: float) -> float:
    """The OADA log-likelihood of ``s`` (a tie of ``d``: ``d!`` times Efron's mean order)."""
    w = 1.0 + s * ev.c
    risk = ev.at_risk + s * ev.c_at_risk
    tied = np.bincount(ev.interval, weights=w, minlength=len(risk))
    fraction = _efron_fractions(ev.interval)
    denominators = risk[ev.interval] - fraction * tied[ev.interval]
    orders = float(np.sum(special.gammaln(np.bincount(ev.interval) + 1.0)))  # log d! per tie
    return float(np.log(w).sum() - np.log(denominators).sum() + orders)


def tada_loglik(ev: Events, lambda0: float, s: float) -> float:
    """The discrete-time TADA log-likelihood of ``(lambda0, s)``."""
    x = lambda0 * (1.0 + s * ev.c) * ev.dt
    survival = lambda0 * (ev.censored[0] + s * ev.censored[1])
    with np.errstate(divide="ignore"):
        return float(np.log(-np.expm1(-x)).sum() - survival)


def _tada_lambda0(ev: Events, s: float) -> float:
    """The ``lambda0`` that maximises the TADA likelihood at ``s`` (concave in ``lambda0``)."""
    exposure = ev.censored[0] + s * ev.censored[1]
    if ev.n == 0:
        return 0.0
    if exposure <= 0:
        return math.inf  # nobody stayed naive: the rate is unbounded
    rate_dt = (1.0 + s * ev.c) * ev.dt

    def slope(lam):  # d LL / d lambda0, times lambda0: decreasing in lambda0
        x = lam * rate_dt
        with np.errstate(over="ignore"):  # x / expm1(x) -> 0 for large x
            return float(np.sum(x / np.expm1(x))) - lam * exposure

    high = ev.n / exposure  # where slope < 0 (x / expm1(x) < 1)
    low = high * 1e-6
    while slope(low) <= 0 and low > 1e-300:
        low *= 1e-6
    return float(optimize.brentq(slope, low, high, rtol=1e-12))


def _profile(ev: Events, model: str, s: float) -> float:
    if model == "oada":
        return oada_loglik(ev, s)
    lam = _tada_lambda0(ev, s)
    return 0.0 if math.isinf(lam) else tada_loglik(ev, lam, s)


def aicc(log_likelihood: float, k: int, n: int) -> float:
    """AICc of a model with ``k`` parameters fitted to ``n`` events (``nan`` if n <= k + 1).

    Examples:
        >>> aicc(-10.0, 1, 12)
        22.4
    """
    if n - k - 1 <= 0:
        return math.nan
    return -2.0 * log_likelihood + 2 * k + 2 * k * (k + 1) / (n - k - 1)


def _maximise(profile, grid: np.ndarray) -> tuple[float, float, int]:
    """``(s, log-likelihood, grid index)`` of the profile's maximum (``s = inf`` at the end)."""
    values = np.array([profile(s) for s in grid])
    i = int(np.argmax(values))
    if i == len(grid) - 1:
        return math.inf, float(values[i]), i
    low, high = grid[max(i - 1, 0)], grid[i + 1]
    res = optimize.minimize_scalar(
        lambda s: -profile(s),
        bounds=(low, high),
        method="bounded",
        options={"xatol": 1e-10 * max(high, 1e-12)},
    )
    if -res.fun >= values[i]:
        return float(res.x), float(-res.fun), i
    return float(grid[i]), float(values[i]), i


def _interval(profile, grid, s_hat, best, i) -> tuple[float, float]:
    """The profile-likelihood 95 % interval of ``s`` around its maximum ``s_hat``."""
    target = best - DROP_95

    def gap(s):
        return profile(s) - target

    top = grid[-1] if math.isinf(s_hat) else s_hat
    low = 0.0 if gap(0.0) >= 0 else optimize.brentq(gap, 0.0, top, rtol=1e-10)
    high = math.inf
    for j in range(i + 1, len(grid)):
        if gap(grid[j]) < 0:
            high = optimize.brentq(gap, max(top, grid[j - 1]), grid[j], rtol=1e-10)
            break
    return float(low), float(high)


def _fit_one(ev: Events, model: str) -> Fit:
    k = 1 if model == "oada" else 2
    asocial = _profile(ev, model, 0.0)
    scale = ev.c_scale
    curve = None
    if scale <= 0:  # nobody was ever connected to a knowledgeable individual
        s, best, (low, high) = math.nan, asocial, (0.0, math.inf)
    else:
        grid = _S_GRID / scale
        s, best, i = _maximise(lambda v: _profile(ev, model, v), grid)
        low, high = _interval(lambda v: _profile(ev, model, v), grid, s, best, i)
        top = 2 * high if math.isfinite(high) else grid[-1]
        points = np.unique(np.concatenate([grid[grid <= top], np.linspace(0, top, 60)]))
        curve = (points, np.array([_profile(ev, model, v) for v in points]))
    lam = social = None
    if model == "tada":
        if math.isinf(s):
            lam, social = 0.0, float(_tada_lambda0(ev, grid[-1]) * grid[-1])
        elif not math.isnan(s):
            lam = _tada_lambda0(ev, s)
            social = lam * s
        else:
            lam = _tada_lambda0(ev, 0.0)
    return Fit(
        model=model,
        s=s,
        s_low=low,
        s_high=high,
        lambda0=lam,
        log_likelihood=best,
        aicc=aicc(best, k, ev.n),
        aicc_asocial=aicc(asocial, k - 1, ev.n),
        n=ev.n,
        log_likelihood_asocial=asocial,
        social_rate=social,
        profile=curve,
    )


def fit(diffusions: list[Diffusion]) -> list[Fit]:
    """OADA and (when every diffusion has times) TADA fitted to the pooled ``diffusions``."""
    ev = events(diffusions)
    models = ["oada", "tada"] if ev.timed else ["oada"]
    return [_fit_one(ev, m) for m in models]


# --- data simulated from the model ------------------------------------------------------------
def simulate(
    weights,
    s: float,
    lambda0: float,
    *,
    demonstrators,
    end: float,
    rng,
    continuous: bool = False,
    individuals: list[str] | None = None,
) -> Diffusion:
    """A diffusion drawn from the additive NBDA model (for power analyses and checks).

    Args:
        weights: ``weights[i, j] = a_ji`` (a dense or sparse square matrix).
        s: Social transmission rate.
        lambda0: Baseline rate.
        demonstrators: Indices knowledgeable from the start.
        end: The end of the observation.
        rng: A ``numpy.random.Generator`` (or a seed).
        continuous: Draw exact times (one acquisition at a time, the rates changing at each);
            by default discrete time: at each of the times ``1 .. end`` every naive ``i``
            acquires with probability ``1 - exp(-rate_i)``, its rate as the network was at
            the previous time (the model TADA fits).
        individuals: Names (default ``"0" .. "n-1"``).
    """
    rng = np.random.default_rng(rng)
    w = sparse.csr_matrix(weights, dtype=float)
    n = w.shape[0]
    times = np.full(n, math.inf)
    times[list(demonstrators)] = 0.0
    if continuous:
        _draw_exact_times(times, w, s, lambda0, end, rng)
    else:
        _draw_discrete_times(times, w, s, lambda0, end, rng)
    names = individuals or [str(k) for k in range(n)]
    steps = None if continuous else np.arange(1.0, int(end) + 1)
    return Diffusion(names, w, times, float(end), True, steps)


def _draw_exact_times(times: np.ndarray, w, s: float, lambda0: float, end: float, rng) -> None:
    """``times`` drawn one acquisition at a time, the rates changing at each (written)."""
    n = len(times)
    knows = np.isfinite(times)
    now = 0.0
    while not knows.all():
        rate = np.where(knows, 0.0, lambda0 * (1.0 + s * (w @ knows.astype(float))))
        now += rng.exponential(1.0 / rate.sum())
        if now > end:
            break
        i = int(rng.choice(n, p=rate / rate.sum()))
        times[i], knows[i] = now, True


def _draw_discrete_times(times: np.ndarray, w, s: float, lambda0: float, end: float, rng) -> None:
    """``times`` drawn at the times ``1 .. end``, the rates as at the previous time (written)."""
    n = len(times)
    knows = np.isfinite(times)
    for step in range(1, int(end) + 1):
        rate = lambda0 * (1.0 + s * (w @ knows.astype(float)))
        new = ~knows & (rng.random(n) < -np.expm1(-rate))
        times[new] = step
        knows |= new
