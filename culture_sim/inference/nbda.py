"""Network-based diffusion analysis (NBDA): is a behaviour spreading along the network?

The additive model of Franz & Nunn (2009) and Hoppitt, Boogert & Laland (2010): an
individual ``i`` that does not yet know the behaviour acquires it at the rate

    lambda0 * (1 + s * sum_j a_ji z_j(t))

where ``a_ji`` is the weight of the edge ``j -> i`` (``i`` observes ``j``), ``z_j(t)`` is 1
once ``j`` has acquired it, ``lambda0`` is the asocial (baseline) rate and ``s`` the social
transmission rate: each unit of connection to a knowledgeable individual adds ``s`` times the
baseline rate. ``s = 0`` is the asocial model.

Two models are fitted by maximum likelihood (``scipy.optimize``), each against its asocial
model by AICc:

- **OADA** (order of acquisition): the likelihood of who acquired next, given who could;
  ``lambda0`` cancels. Individuals recorded at the same time (or the same order) are a tied
  group: each was at risk with the network as it was before any of them acquired (none of
  them learns from another), and the group's probability, the sum over its orders, is
  ``d!`` times Efron's approximation of the mean over them (OADA is a proportional-hazards
  partial likelihood, and Efron's is the standard treatment of tied times there; it is
  exact when the tied have the same rate);
- **TADA** (time of acquisition, constant ``lambda0``), in discrete time: the observation is
  cut at every recorded time (and, in a results folder, at every exposure); during an
  interval ``(t_{k-1}, t_k]`` the rate stays as the network was at ``t_{k-1}``, so an
  individual recorded at ``t_k`` acquired in that interval with probability
  ``1 - exp(-rate * (t_k - t_{k-1}))``, and one still naive survived it with
  ``exp(-rate * (t_k - t_{k-1}))``. This is the exact likelihood of data recorded at discrete
  times (daily observations; the exposures of a culture_sim run) and handles ties the same
  way; individuals never seen to acquire are censored at the end of the observation.

The 95 % interval of ``s`` is the profile-likelihood one: every ``s >= 0`` whose profile
log-likelihood (maximised over ``lambda0`` for TADA) is within ``chi2_1(0.95) / 2`` of the
maximum; ``s = inf`` means no asocial acquisition is detectable (the baseline goes to 0 and
every acquisition is explained by connections). Several diffusions (the runs of a results
folder, several groups of animals) are pooled: one ``s`` and one ``lambda0`` for all, their
log-likelihoods summed.

Typical use::

    from culture_sim.inference.nbda import fit, folder_diffusions, read_user_data
    data = read_user_data("acquisitions.csv", "edges.txt")   # or folder_diffusions("reports/x")
    for group, diffusions in data.groups.items():
        for f in fit(diffusions):
            print(group, f.model, f.s, f.s_low, f.s_high)
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy import optimize, sparse, special, stats

from ..scenario.errors import ScenarioError

__all__ = [
    "Diffusion",
    "Events",
    "Fit",
    "COLUMNS",
    "events",
    "oada_loglik",
    "tada_loglik",
    "fit",
    "aicc",
    "read_network",
    "read_user_data",
    "folder_diffusions",
    "write_results",
    "run_nbda",
    "simulate",
    "profile_figure",
    "Dataset",
    "FIGURE",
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
#: The figure of the profile likelihoods.
FIGURE = "nbda_profile.png"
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
    knows = np.isfinite(times)
    if continuous:
        now = 0.0
        while not knows.all():
            rate = np.where(knows, 0.0, lambda0 * (1.0 + s * (w @ knows.astype(float))))
            now += rng.exponential(1.0 / rate.sum())
            if now > end:
                break
            i = int(rng.choice(n, p=rate / rate.sum()))
            times[i], knows[i] = now, True
    else:
        for step in range(1, int(end) + 1):
            rate = lambda0 * (1.0 + s * (w @ knows.astype(float)))
            new = ~knows & (rng.random(n) < -np.expm1(-rate))
            times[new] = step
            knows |= new
    names = individuals or [str(k) for k in range(n)]
    steps = None if continuous else np.arange(1.0, int(end) + 1)
    return Diffusion(names, w, times, float(end), True, steps)


# --- reading data -----------------------------------------------------------------------------
@dataclass
class Dataset:
    """The diffusions to fit, grouped (one fit per group), and what to say about them.

    Attributes:
        groups: Group label (``""`` for one group; the ``point_id`` of each sweep point of a
            results folder when it has several) -> its diffusions, pooled.
        source: What the data are, for ``nbda.md``.
        notes: Choices made on the data, for ``nbda.md``.
        out: The default output folder.
        group_column: The column of ``nbda.csv`` naming the group (when there are several).
    """

    groups: dict[str, list[Diffusion]]
    source: str
    notes: list[str]
    out: Path
    group_column: str = "point_id"


def _bad(file, field: str, expected: str, got: str | None = None) -> ScenarioError:
    return ScenarioError(field, expected, got, file=str(file))


def read_network(path, undirected: bool = False):
    """Read an edge list or GraphML file as ``graph: {kind: file}`` does (``u v`` = v observes u).

    Raises:
        ScenarioError: Naming the file and the line or edge that is wrong.
    """
    from ..scenario.graphs import read_graph_file

    try:
        return read_graph_file(str(path), "auto", undirected)
    except ScenarioError as e:
        where = e.path.replace("graph.path", "").strip(" ()")
        raise _bad(path, where, e.expected, e.got) from None


def _weights(graph, nodes: list[str], attention: bool = False) -> sparse.csr_matrix:
    """``[i, j] = a_ji`` over ``nodes``; ``attention``: each row divided by its sum."""
    import networkx as nx

    out = sparse.csr_matrix(nx.to_scipy_sparse_array(graph, nodelist=nodes, weight="weight").T)
    if attention:
        total = np.asarray(out.sum(axis=1)).ravel()
        inverse = np.divide(1.0, total, where=total > 0, out=np.zeros_like(total))
        out = sparse.csr_matrix(sparse.diags(inverse) @ out)
    return out


def _csv_rows(path: Path):
    """``(header, [(line number, cells)])`` of a CSV file, every row the header's length."""
    if not path.is_file():
        raise _bad(path, "", "an existing CSV file")
    try:
        with open(path, newline="", encoding="utf-8-sig") as fh:
            rows = [(reader_line, row) for reader_line, row in _numbered(csv.reader(fh))]
    except (UnicodeDecodeError, csv.Error, OSError) as e:
        raise _bad(path, "", "a readable UTF-8 CSV file", f"a {type(e).__name__}") from None
    if not rows:
        raise _bad(path, "", "a header line with the columns individual and time (or order)")
    header = [h.strip() for h in rows[0][1]]
    for line, row in rows[1:]:
        if len(row) != len(header):
            raise _bad(path, f"line {line}", f"{len(header)} fields (as the header)", f"{len(row)}")
    return header, rows[1:]


def _numbered(reader):
    for row in reader:
        if any(cell.strip() for cell in row):
            yield reader.line_num, row


_TRUE, _FALSE = {"true", "yes", "1"}, {"false", "no", "0", ""}


def _number(text: str, path, field: str, what: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise _bad(path, field, what, "not a number") from None
    if not math.isfinite(value) or value < 0:
        raise _bad(path, field, what, "a negative number" if value < 0 else "not finite")
    return value


def read_user_data(
    acquisitions,
    network,
    *,
    end: float | None = None,
    undirected: bool = False,
    ties: str = "apart",
) -> Dataset:
    """A diffusion from a CSV of acquisitions and a network file.

    The CSV has a column ``individual`` and a column ``time`` (or ``order``): empty = never
    seen to acquire, 0 = knowledgeable from the start; an optional ``demonstrator`` column
    (true/false) marks those knowledgeable from the start too. Individuals of the network
    that the CSV does not list never acquired. ``end`` is the end of the observation (default
    the last time recorded).

    Raises:
        ScenarioError: A missing file or column, a malformed line, a negative or non-numeric
            time, an individual not in the network or listed twice (naming file and field).
    """
    path = Path(acquisitions)
    graph = read_network(network, undirected)
    header, rows = _csv_rows(path)
    if "individual" not in header:
        raise _bad(path, "individual", "a column named individual")
    column = next((c for c in ("time", "order") if c in header), None)
    if column is None:
        raise _bad(path, "time", "a column named time (or order)")
    nodes = list(graph.nodes)
    times = _acquisition_times(path, header, rows, column, set(nodes), network)
    t = np.array([times.get(v, math.inf) for v in nodes])
    acquired = t[np.isfinite(t) & (t > 0)]
    if not len(acquired):
        raise _bad(path, column, "at least one individual that acquired after the start")
    last = float(acquired.max())
    if end is not None and end < last:
        raise _bad(
            "--end",
            "",
            f"an end of the observation at or after the last {column}",
            f"{end:g} < {last:g}",
        )
    notes = [
        f"individuals: {len(nodes)} (network), of which {int((t == 0).sum())} "
        f"knowledgeable from the start and {len(acquired)} acquired"
    ]
    unlisted = len(nodes) - len(times)
    if unlisted:
        notes.append(f"{unlisted} individual(s) of the network not in the CSV: never acquired")
    if column == "order":
        notes.append("an order only: OADA alone (TADA needs times)")
    d = Diffusion(
        nodes, _weights(graph, nodes), t, last if end is None else float(end), column == "time"
    )
    d.ties = ties
    notes.append(_TIES[ties])
    source = f"acquisitions {path}, network {network}" + (" (undirected)" if undirected else "")
    return Dataset({"": [d]}, source, notes, path.parent)


def _acquisition_times(path: Path, header, rows, column: str, known: set, network) -> dict:
    """``{individual: time}`` of the CSV's lines (``inf``: never acquired; 0: from the start).

    Raises:
        ScenarioError: A line without a name, with a name not in the network or listed
            before, a malformed time or demonstrator flag.
    """
    times: dict = {}
    what = f"a {column} >= 0 (0: knowledgeable from the start; empty: never acquired)"
    for line, row in rows:
        cells = dict(zip(header, (c.strip() for c in row), strict=True))
        name = cells["individual"]
        if not name:
            raise _bad(path, f"line {line}, individual", "a name")
        if name not in known:
            raise _bad(
                path,
                f"line {line}, individual",
                f"an individual of the network {network}",
                "a name that is not in it",
            )
        if name in times:
            raise _bad(
                path, f"line {line}, individual", "each individual once", "a name listed before"
            )
        text = cells[column]
        value = math.inf if not text else _number(text, path, f"line {line}, {column}", what)
        flag = cells.get("demonstrator", "").lower()
        if flag not in _TRUE | _FALSE:
            raise _bad(path, f"line {line}, demonstrator", "true or false (or empty)")
        if flag in _TRUE:
            if text and value != 0:
                raise _bad(path, f"line {line}, {column}", "0 or empty for a demonstrator")
            value = 0.0
        times[name] = value
    return times


#: What each treatment of ties means, for ``nbda.md``.
_TIES = {
    "apart": "ties apart: individuals recorded at the same time did not learn from each other",
    "together": "ties together: individuals recorded at the same time count as knowledgeable "
    "to everyone observing them from that time on (in a run, an imitator watches its "
    "model's performance of the same exposure, which may be the model's first of it)",
}
#: The columns of a results folder's acquisitions.csv the fit reads.
_ACQUISITION_COLUMNS = ("run_id", "agent", "first_exposure")


def _folder_scenario(folder: Path):
    """The folder's scenario (from its manifest), its graph file path made absolute."""
    from pydantic import ValidationError

    from ..batch.manifest import read_manifest
    from ..scenario.schema import Scenario

    manifest = read_manifest(folder) or {}
    scen = manifest.get("scenario") or {}
    content = scen.get("content")
    if not isinstance(content, dict):
        raise _bad(folder / "manifest.json", "scenario.content", "the scenario of the runs")
    graph = dict(content.get("graph") or {})
    if graph.get("kind") == "file" and not Path(graph["path"]).is_absolute():
        base = Path(scen["path"]).parent if scen.get("path") else Path.cwd()
        graph["path"] = str((base / graph["path"]).resolve())
        content = {**content, "graph": graph}
    try:
        return Scenario.model_validate(content)
    except ValidationError as e:
        raise _bad(
            folder / "manifest.json",
            "scenario.content",
            "a valid scenario",
            f"{e.error_count()} problem(s)",
        ) from None


def _run_diffusion(spec, rows, file: Path, ties: str) -> Diffusion:
    """The diffusion of one run: its graph rebuilt, its acquisitions from ``rows``."""
    from ..scenario.parts import build_parts
    from ..scenario.schema import Scenario

    parts = build_parts(Scenario.model_validate(spec.scenario), spec.seed)
    nodes = list(parts.graph.nodes)
    index = {v: k for k, v in enumerate(nodes)}
    times = np.full(len(nodes), math.inf)
    exposures = int(spec.scenario["exposures"])
    for agent, first in zip(rows["agent"].astype(str), rows["first_exposure"], strict=True):
        if agent not in index:
            raise _bad(
                file, "agent", f"an agent of run {spec.run_id}'s graph", "a name that is not in it"
            )
        if first == first:  # not empty
            if not 0 <= first < exposures:
                raise _bad(
                    file, "first_exposure", f"an exposure 0 .. {exposures - 1}", f"{first:g}"
                )
            times[index[agent]] = float(first) + 1.0  # acquired during exposure `first`
    for s in parts.specs:
        if s.is_demonstrator:
            times[index[s.id]] = 0.0
    weights = _weights(parts.graph, nodes, attention=True)
    steps = np.arange(1.0, exposures + 1)  # every exposure is an observation
    return Diffusion(nodes, weights, times, float(exposures), True, steps, ties)


def folder_diffusions(folder, ties: str = "together") -> Dataset:
    """The diffusions of a results folder: one per run, pooled per sweep point.

    Each run's graph is rebuilt from the manifest's scenario and seed. Time ``k`` is the end
    of exposure ``k - 1`` (an arm whose ``first_exposure`` is ``e`` acquired during exposure
    ``e``); demonstrators know the behaviour from the start; the observation ends after the
    last exposure. By default (``ties="together"``) an arm counts as knowledgeable to the
    others from the exposure in which it acquired: an imitator watches its model's
    performance of the same exposure, and in the karate study more than a quarter of the
    acquisitions followed a model that acquired in that exposure. The weight ``a_ji`` is the
    probability that ``i`` attends to ``j`` in an exposure (the edge's weight over the sum
    of ``i``'s incoming weights), so a connection of 1 means every model ``i`` may watch
    knows the behaviour.

    Raises:
        ScenarioError: No acquisitions.csv or manifest, missing columns, unknown agents.
    """
    from ..scenario.runs import expand_runs

    folder = Path(folder)
    file, frame = _read_acquisitions(folder)
    scenario = _folder_scenario(folder)
    specs = {s.run_id: s for s in expand_runs(scenario)}
    groups: dict[int, list[Diffusion]] = {}
    for run_id, rows in frame.groupby("run_id", sort=True):
        spec = specs.get(int(run_id))
        if spec is None:
            raise _bad(file, "run_id", "a run of the folder's scenario", f"{run_id}")
        groups.setdefault(spec.point_id, []).append(_run_diffusion(spec, rows, file, ties))
    if not groups:
        raise _bad(file, "", "at least one run's acquisitions")
    notes = _folder_notes(frame, scenario, groups, ties)
    label = {k: ("" if len(groups) == 1 else str(k)) for k in groups}
    return Dataset(
        {label[k]: v for k, v in sorted(groups.items())}, f"results folder {folder}", notes, folder
    )


def _read_acquisitions(folder: Path) -> tuple:
    """``(file, frame)``: the folder's acquisitions.csv, its ``first_exposure`` as numbers."""
    import pandas as pd

    file = folder / "acquisitions.csv"
    if not file.is_file():
        raise _bad(
            folder, "", "a results folder with acquisitions.csv (written by culture-sim run)"
        )
    try:
        frame = pd.read_csv(file, dtype={"agent": str})
    except (pd.errors.ParserError, UnicodeDecodeError, ValueError) as e:
        raise _bad(file, "", "a CSV file", f"a {type(e).__name__}") from None
    for c in _ACQUISITION_COLUMNS:
        if c not in frame.columns:
            raise _bad(file, c, f"a column named {c}")
    first = pd.to_numeric(frame["first_exposure"], errors="coerce")
    if (first.isna() & frame["first_exposure"].notna()).any():
        raise _bad(file, "first_exposure", "an exposure number (or empty)", "text")
    if not first.notna().any():
        raise _bad(file, "first_exposure", "at least one imitator that acquired")
    return file, frame.assign(first_exposure=first)


def _folder_notes(frame, scenario, groups: dict, ties: str) -> list[str]:
    """What the report says of a folder's diffusions: runs, points, ties, traditions, choice."""
    n_runs = sum(len(v) for v in groups.values())
    notes = [
        f"runs: {n_runs}, pooled per sweep point ({len(groups)} point(s)); one exposure = one "
        "unit of time; the network weights are attention probabilities",
    ]
    notes.append(_TIES[ties])
    if "tradition" in frame.columns and frame["tradition"].nunique() > 1:
        notes.append(
            f"{frame['tradition'].nunique()} traditions were acquired: the fit is of "
            "acquiring any seeded tradition"
        )
    choice = (scenario.model_dump(mode="json").get("transmission") or {}).get("choice")
    if choice not in (None, "weight"):
        notes.append(
            f"transmission.choice is {choice}: attention is not in proportion to "
            "the weights the fit assumes"
        )
    return notes


# --- writing results --------------------------------------------------------------------------
def _text(x, digits: int = 4) -> str:
    if x is None:
        return "-"
    if isinstance(x, float) and not math.isfinite(x):
        return "inf" if x > 0 else ("-inf" if x < 0 else "nan")
    return f"{x:.{digits}g}" if isinstance(x, float) else str(x)


def _verdict(f: Fit) -> str:
    delta = f.aicc_asocial - f.aicc
    if not math.isfinite(delta):
        return "too few acquisitions for AICc"
    weight = 1.0 / (1.0 + math.exp(-min(delta, 700.0) / 2))
    if delta > 2:
        which = "social transmission is supported"
    elif delta < -2:
        which = "the asocial model is better supported"
    else:
        which = "no clear difference"
    return f"{which} (delta AICc {delta:.2f}, Akaike weight of the social model {weight:.3f})"


_MEANING = """\
## What `s` means

A naive individual `i` acquires at the rate `lambda0 * (1 + s * C_i(t))`, where `C_i(t)` is the
summed weight of the edges from individuals that already know the behaviour to `i`. `s` is
how many times the baseline (asocial) rate each unit of that connection adds: `s = 0` is
independent (asocial) learning; `1 + s` is how much faster an individual learns with one unit
of connection to knowledgeable individuals than with none. `s = inf` means no acquisition
without such a connection is detectable (the baseline goes to 0; TADA then gives the social
rate `lambda0 * s`). OADA uses the order of acquisition only; TADA also the times, with a
constant baseline `lambda0` (per unit of time).
"""

_METHOD = """\
## Method

Maximum likelihood (scipy.optimize), the interval of `s` from the profile likelihood (the `s`
within chi-squared(1, 0.95) / 2 = {drop:.3f} log-likelihood units of the maximum, TADA's
maximised over `lambda0` at each `s`), AICc with the number of acquisition events as the
sample size (OADA: 1 parameter against 0; TADA: 2 against 1). Diffusions of a group are
pooled (one `s` and one `lambda0`). TADA is in discrete time: the observation is cut at every
recorded time (in a results folder: at every exposure), the rates of an interval are those of
the network at its start, and an individual recorded at `t_k` acquired somewhere in
`(t_(k-1), t_k]`. Individuals recorded at the same time are tied: none of them learned from
another, and OADA gives the group the probability of any of its orders (`d!` times Efron's
approximation of their mean, exact when the tied have the same rate).
"""


def _markdown(data: Dataset, fits: dict[str, list[Fit]], figure: bool) -> str:
    lines = ["# Network-based diffusion analysis", "", f"Data: {data.source}.", ""]
    lines += [f"- {n}" for n in data.notes] + [""]
    for group, rows in fits.items():
        if group:
            lines += [f"## {data.group_column} {group}", ""]
        lines += [
            "| model | s | 95 % interval | lambda0 | log-likelihood | AICc | AICc asocial | n |",
            "|---|---|---|---|---|---|---|---|",
        ]
        for f in rows:
            lines.append(
                f"| {f.model} | {_text(f.s)} | [{_text(f.s_low)}, {_text(f.s_high)}] | "
                f"{_text(f.lambda0)} | {_text(f.log_likelihood, 6)} | {_text(f.aicc, 6)} | "
                f"{_text(f.aicc_asocial, 6)} | {f.n} |"
            )
        lines.append("")
        for f in rows:
            extra = (
                f"; social rate lambda0 * s = {_text(f.social_rate)}"
                if f.social_rate is not None
                else ""
            )
            lines.append(f"- {f.model.upper()}: {_verdict(f)}{extra}.")
        lines.append("")
    if figure:
        lines += [f"![The profile log-likelihood of s, its 95 % interval]({FIGURE})", ""]
    lines += [_MEANING, _METHOD.format(drop=DROP_95)]
    return "\n".join(lines)


def write_results(out, data: Dataset, fits: dict[str, list[Fit]], plots: bool = True) -> list[Path]:
    """Write ``nbda.csv``, ``nbda.md`` and (``plots``) ``nbda_profile.png`` into ``out``.

    Everything is made first, then each file written whole (a temporary renamed over it,
    never through a link planted in the folder): a failure leaves no file half-written.
    """
    from ..batch.safe_io import write_atomic

    def cell(value) -> str:  # as the results tables write numbers: repr, empty for None
        return (
            "" if value is None else repr(float(value)) if isinstance(value, float) else str(value)
        )

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    columns = ([data.group_column] if len(fits) > 1 else []) + list(COLUMNS)
    lines = [",".join(columns)]
    for group, rows in fits.items():
        for f in rows:
            values = ([group] if len(fits) > 1 else []) + [f.row()[c] for c in COLUMNS]
            lines.append(",".join(cell(v) for v in values))
    figure = profile_figure(fits) if plots else None
    files = {
        "nbda.csv": ("\n".join(lines) + "\n").encode(),
        "nbda.md": _markdown(data, fits, figure is not None).encode(),
    }
    if figure is not None:
        files[FIGURE] = figure
    return [write_atomic(out / name, content) for name, content in files.items()]


def run_nbda(
    folder=None,
    *,
    acquisitions=None,
    network=None,
    out=None,
    end: float | None = None,
    undirected: bool = False,
    ties: str | None = None,
    plots: bool = True,
) -> list[Path]:
    """``culture-sim nbda``: read the data, fit OADA and TADA, write the results.

    The results are nbda.csv, nbda.md and (``plots``) the figure of the profile likelihoods.

    ``ties`` (``apart`` or ``together``, see :class:`Diffusion`) defaults to ``together`` for
    a results folder and ``apart`` (the standard model) for other data.

    Raises:
        ScenarioError: Bad input (nothing is written).
    """
    if folder is not None:
        data = folder_diffusions(folder, ties or "together")
    else:
        data = read_user_data(
            acquisitions, network, end=end, undirected=undirected, ties=ties or "apart"
        )
    fits = {group: fit(diffusions) for group, diffusions in data.groups.items()}
    return write_results(out if out is not None else data.out, data, fits, plots)


def profile_figure(fits: dict[str, list[Fit]]) -> bytes | None:
    """``nbda_profile.png``: each model's profile log-likelihood of ``s``, its 95 % interval."""
    from matplotlib.figure import Figure

    from ..figures.core import png_bytes

    panels = [(g, f) for g, rows in fits.items() for f in rows if f.profile is not None]
    if not panels:
        return None
    fig = Figure(figsize=(4.2 * min(len(panels), 4), 3.2 * math.ceil(len(panels) / 4)))
    for k, (group, f) in enumerate(panels):
        ax = fig.add_subplot(math.ceil(len(panels) / 4), min(len(panels), 4), k + 1)
        x, y = f.profile
        ax.plot(1 + x, y - f.log_likelihood, color="C0")  # 1 + s: s = 0 on a log axis
        ax.axhline(-DROP_95, color="0.5", lw=0.8, ls="--")
        for end in (f.s_low, f.s_high):
            if math.isfinite(end):
                ax.axvline(1 + end, color="C1", lw=0.8)
        ax.set_xscale("log")
        ax.set_xlim(1, 1 + x[-1])
        ax.set_ylim(max(float(np.min(y - f.log_likelihood)), -6 * DROP_95), 0.5)
        label = f"{f.model.upper()}" + (f", point {group}" if group else "")
        ax.set_title(
            f"{label}: s = {_text(f.s, 3)} [{_text(f.s_low, 3)}, {_text(f.s_high, 3)}]", fontsize=8
        )
        ax.set_xlabel("1 + s (interval: orange; 95 % drop: dashed)")
        ax.set_ylabel("profile log-likelihood - maximum")
    fig.tight_layout()
    return png_bytes(fig)
