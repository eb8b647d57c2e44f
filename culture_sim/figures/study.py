"""Figures of the cultural-transmission studies (``scenarios/studies/``), in the plots registry.

Registered with :func:`~culture_sim.figures.core.figure`, drawn by
:func:`~culture_sim.figures.core.plot_results`
(``culture-sim plot DIR``, and after ``culture-sim run``) for every results folder they apply to:

``study_fidelity``
    Replication fidelity against the origin (and the parent) by generation, mean over replicates
    with a 95 % confidence band (Student t, clipped to the measure's bounds), one line per
    sweep point. Applies to chains and trees with at least three imitator generations.
``study_convergence``
    ``converged_tick`` (in exposure windows) of every run by sweep point, with the mean and its
    95 % interval over the runs that converged, and the share of runs that converged. Applies to
    populations without a demonstrator (emergence).
``study_majority``
    ``majority_share`` by exposure (mean and 95 % band over runs), one line per sweep point:
    how fast a population converges on one behaviour (conformity).
``study_spread``
    Share of imitators reproducing the single demonstrator's behaviour by exposure, one line
    per sweep point (e.g. prestige bias with the demonstrator at a hub or a leaf).
``study_diversity``
    Within runs: ``traditions`` and ``consensus`` by sweep point. Across replicates: how many
    different emergent behaviours the runs of each point produced and their Gini-Simpson
    diversity (:func:`~culture_sim.measures.diversity_over_runs`), from ``ticks.csv`` when the
    folder has it, else by replaying the runs (they are deterministic).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
from scipy.special import stdtrit

from .. import measures
from ..scenario.runs import expand_runs
from ..scenario.schema import Scenario
from .core import figure, figure_title, new_figure, suptitle
from .results import Results

__all__ = [
    "point_labels",
    "mean_ci",
    "emergent_behaviours",
    "fidelity_by_generation",
    "majority_by_exposure",
    "spread_by_exposure",
    "imitation_summary",
    "imitator_exposures",
    "FIDELITY_PANELS",
    "MAX_REPLAYED_RUNS",
]

#: Measures drawn by ``study_fidelity``: (column, axis label).
FIDELITY_PANELS = (
    ("shape_disparity_to_origin", "shape disparity to origin"),
    ("trace_distance_to_origin", "trace distance to origin"),
    ("action_edit_distance_to_origin", "action edit distance to origin"),
    ("shape_disparity_to_model", "shape disparity to parent"),
)
#: The values each drawn measure can take: its intervals are kept inside them.
BOUNDS = {
    "shape_disparity_to_origin": (0.0, 1.0),
    "shape_disparity_to_model": (0.0, 1.0),
    "trace_distance_to_origin": (0.0, np.inf),
    "action_edit_distance_to_origin": (0.0, 1.0),
    "converged_tick": (0.0, np.inf),
    "traditions": (0.0, np.inf),
    "consensus": (0.0, 1.0),
}
#: Points drawn by the per-point figures at most (a design's many points: culture-sim analyse).
MAX_POINTS = 30
#: ``study_diversity`` replays at most this many runs when the folder has no ticks.csv.
MAX_REPLAYED_RUNS = 400


def point_labels(res: Results) -> dict[tuple, str]:
    """Sweep point (tuple of swept values) -> its label (points.csv's), in run order."""
    return {key: res.point_label(key) for key in res.points()}


def mean_ci(values, level: float = 0.95, bounds=None) -> tuple[float, float, float]:
    """Mean and its Student-t confidence interval; NaNs ignored.

    With ``bounds`` (the values the measure can take), the interval is clipped to them (a
    symmetric interval of a share near 1 goes above 1). ``culture-sim analyse`` uses it
    below the run count where it bootstraps (:func:`culture_sim.analysis.intervals.mean_interval`).
    Bands are not bootstrapped: resampling the thousands of arms of a population's generation
    costs more than the rest of its figure, and with many values the two intervals agree.

    Examples:
        >>> m, lo, hi = mean_ci([1.0, 2.0, 3.0])
        >>> m, round(lo, 3), round(hi, 3)
        (2.0, -0.484, 4.484)
        >>> mean_ci([1.0, 1.0, 1.0, 0.2], bounds=(0, 1))[2] <= 1
        True
    """
    x = np.asarray(values, dtype=float)
    x = x[~np.isnan(x)]
    if x.size == 0:
        return (np.nan, np.nan, np.nan)
    m = float(x.mean())
    if x.size == 1:
        return (m, m, m)
    t = float(stdtrit(x.size - 1, 0.5 + level / 2))  # the t quantile, as scipy.stats.t.ppf
    half = t * float(x.std(ddof=1)) / math.sqrt(x.size)
    if bounds is None:
        return (m, m - half, m + half)
    return (m, max(m - half, bounds[0]), min(m + half, bounds[1]))


def _point_of(df, swept: list[str]):
    """Column of sweep-point tuples for the rows of ``df``."""
    if not swept:
        return [()] * len(df)
    return list(df[swept].itertuples(index=False, name=None))


def _last_exposures(df):
    """The rows of each agent's last recorded exposure in each run."""
    last = df.groupby(["run_id", "agent"])["exposure"].transform("max")
    return df[df["exposure"] == last]


def imitator_exposures(res: Results, last: bool = False):
    """The imitators' exposure rows with their sweep point's label (column ``point``).

    ``last``: only each imitator's last recorded exposure in each run (in the generational
    protocol, its demonstration exposure).
    """
    df = res.exposures[res.exposures["role"] == "imitator"]
    df = df.assign(point=res.labels_of(df))
    return _last_exposures(df) if last else df


def imitation_summary(res: Results, early: int = 4):
    """One row per sweep point and imitator: how fast, how well and *what* it imitated.

    Used for the ALICE-option studies (``scenarios/studies/fig10_correspondence.yaml``,
    ``granularity.yaml``, ``history.yaml``). Means over replicates of: the error in the first
    learning exposure, in exposure ``early`` and in the last recorded one; the library size
    (keys, actions) and the distinct actions at the end; trace distance and shape disparity
    to the model and to the origin, action identity to the origin; and ``same_shape``, the
    runs whose last exposure has the origin's shape (Procrustes disparity < 0.05).

    Returns:
        A ``pandas.DataFrame`` indexed by ``(point, agent)`` (point labels as
        :func:`point_labels`), with ``runs`` the replicates counted.
    """
    df = imitator_exposures(res)
    last = _last_exposures(df)
    keys = ["point", "agent"]
    out = pd.DataFrame(
        {
            "runs": last.groupby(keys, sort=False)["run_id"].nunique(),
            "error_first": df[df["exposure"] == 0].groupby(keys, sort=False)["error"].mean(),
            f"error_{early}": df[df["exposure"] == early].groupby(keys, sort=False)["error"].mean(),
        }
    )
    g = last.groupby(keys, sort=False)
    for col, name in (
        ("error", "error_last"),
        ("library_keys", "keys"),
        ("library_actions", "actions"),
        ("distinct_actions", "distinct"),
        ("trace_distance_to_model", "trace_to_model"),
        ("shape_disparity_to_model", "shape_to_model"),
        ("trace_distance_to_origin", "trace_to_origin"),
        ("shape_disparity_to_origin", "shape_to_origin"),
        ("action_identity_to_origin", "identity_to_origin"),
    ):
        out[name] = g[col].mean()
    out["same_shape"] = g["shape_disparity_to_origin"].apply(lambda x: int((x < 0.05).sum()))
    return out


def fidelity_by_generation(res: Results):
    """Long table ``point, generation, measure, mean, lo, hi, n`` behind ``study_fidelity``.

    ``point`` is the sweep point's label (:func:`point_labels`); each generation's rows are the
    imitators' last recorded exposure (the demonstration exposure in the generational protocol).
    """
    df = res.exposures
    df = df[(df["role"] == "imitator") & df["generation"].notna()]
    if df.empty:
        return pd.DataFrame(columns=["point", "generation", "measure", "mean", "lo", "hi", "n"])
    df = _last_exposures(df).copy()
    df["point"] = res.labels_of(df)
    groups = list(df.groupby(["point", "generation"], sort=False))
    cells = [(point, gen, g, col) for (point, gen), g in groups for col, _ in FIDELITY_PANELS]
    found = {k: mean_ci(g[col], bounds=BOUNDS[col]) for k, (_, _, g, col) in enumerate(cells)}
    rows = []
    for k, (point, gen, g, col) in enumerate(cells):
        m, lo, hi = found[k]
        rows.append(
            {
                "point": point,
                "generation": int(gen),
                "measure": col,
                "mean": m,
                "lo": lo,
                "hi": hi,
                "n": int(g[col].notna().sum()),
            }
        )
    return pd.DataFrame(rows)


@figure("study_fidelity")
def study_fidelity(res: Results):
    """Fidelity vs generation with 95 % confidence bands (chains and trees)."""
    ex = res.exposures
    gens = ex.loc[(ex["role"] == "imitator") & ex["generation"].notna(), "generation"]
    if gens.nunique() < 3:
        return None
    labels = point_labels(res)
    if len(labels) > MAX_POINTS:
        return None  # a design's points: culture-sim analyse draws them per parameter
    table = fidelity_by_generation(res)
    fig, axes = new_figure(2, 2, width=10, height=7)
    for ax, (col, label) in zip(axes.ravel(), FIDELITY_PANELS, strict=True):
        for k, name in enumerate(labels.values()):
            t = table[(table["measure"] == col) & (table["point"] == name)]
            t = t.sort_values("generation")
            if t["mean"].notna().sum() == 0:
                continue
            color = f"C{k % 10}"
            ax.plot(t["generation"], t["mean"], "-o", ms=3, color=color, label=name)
            ax.fill_between(t["generation"], t["lo"], t["hi"], color=color, alpha=0.2, lw=0)
        ax.set_xlabel("generation")
        ax.set_ylabel(label)
        ax.xaxis.get_major_locator().set_params(integer=True)
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    n_rep = int(table["n"].min()) if len(table) else 0
    suptitle(
        fig,
        figure_title(
            res,
            "fidelity by generation (last exposure of each generation; "
            f"mean and 95% CI over >= {n_rep} replicates)",
        ),
        12,
    )
    return fig


def _emergence_runs(res: Results):
    """runs.csv rows of a folder without demonstrators (or ``None``)."""
    runs = res.runs
    if runs is None or len(runs) == 0 or "converged_tick" not in runs.columns:
        return None
    if (res.exposures["role"] == "demonstrator").any():
        return None
    runs = runs[runs["status"] == "ok"].copy()
    if runs.empty:
        return None
    runs["point"] = res.labels_of(runs)
    return runs


def _ticks_per_window(res: Results) -> int:
    c = res.content or {}
    return int(c.get("ticks_per_exposure") or 72)


def _jitter(k: int, n: int, seed: int = 0) -> np.ndarray:
    return k + np.random.default_rng(seed + k).uniform(-0.18, 0.18, n)


@figure("study_convergence")
def study_convergence(res: Results):
    """Convergence time by sweep point (topology, ring size, ...) for emergence studies."""
    runs = _emergence_runs(res)
    if runs is None:
        return None
    labels = point_labels(res)
    if len(labels) > MAX_POINTS:
        return None  # a design's points: culture-sim analyse draws them per parameter
    T = _ticks_per_window(res)
    fig, (ax, ax2) = new_figure(1, 2, width=10, height=3.8, gridspec_kw={"width_ratios": [3, 1.3]})
    conv = runs["converged_tick"].astype(float) / T
    top = np.nanmax(conv.to_numpy()) if conv.notna().any() else 1.0
    ceiling = (res.learning_exposures or top) * 1.05
    shares = []
    for k, key in enumerate(labels.values()):
        sel = (runs["point"] == key).to_numpy()
        c = conv[sel].to_numpy()
        ok = ~np.isnan(c)
        ax.scatter(_jitter(k, ok.sum()), c[ok], s=14, color=f"C{k % 10}", alpha=0.8)
        ax.scatter(
            _jitter(k, (~ok).sum(), 7),
            np.full((~ok).sum(), ceiling),
            s=18,
            facecolors="none",
            edgecolors=f"C{k % 10}",
            alpha=0.8,
        )
        m, lo, hi = mean_ci(c, bounds=BOUNDS["converged_tick"])
        if not np.isnan(m):
            ax.errorbar(
                [k + 0.3], [m], yerr=[[m - lo], [hi - m]], fmt="D", ms=5, color="black", capsize=3
            )
        shares.append(ok.mean() if len(c) else np.nan)
    ax.axhline(ceiling, color="0.6", lw=0.6, ls=":")
    ax.text(len(labels) - 0.5, ceiling, " never", va="center", fontsize=7, color="0.4")
    ax.set_xticks(range(len(labels)), list(labels.values()), rotation=15)
    ax.set_ylabel("converged at (exposure windows)")
    ax.set_title("convergence time: runs, mean and 95% CI of converged runs", fontsize=9)
    ax.grid(axis="y", alpha=0.3)
    ax2.bar(range(len(labels)), shares, color=[f"C{k % 10}" for k in range(len(labels))])
    ax2.set_xticks(range(len(labels)), list(labels.values()), rotation=30, fontsize=8)
    ax2.set_ylim(0, 1.05)
    ax2.set_ylabel("share of runs converged")
    suptitle(
        fig,
        figure_title(res, f"convergence (max_period {(res.content or {}).get('max_period', 1)})"),
        12,
    )
    return fig


def _parse_actions(col) -> np.ndarray:
    return np.array([[int(x) for x in str(a).split("|")] for a in col], dtype=np.int64)


def emergent_behaviours(res: Results, max_replayed: int = MAX_REPLAYED_RUNS) -> dict | None:
    """``{run_id: [(lengths, actions), ...]}``: each imitator's last recorded exposure per run.

    From ``ticks.csv`` when present; otherwise the runs are replayed from the manifest's
    resolved scenario (at most ``max_replayed`` runs; ``None`` beyond, or without a manifest).
    Made once per :class:`Results` (:meth:`Results.kept`).
    """
    return res.kept("emergent", lambda: _emergent_behaviours(res, max_replayed))


def _emergent_behaviours(res: Results, max_replayed: int) -> dict | None:
    """:func:`emergent_behaviours`, made."""
    ex = res.exposures
    imitators = ex[ex["role"] == "imitator"]
    lengths = {
        (r, a): tuple(float(x) for x in str(ln).split("|"))
        for r, a, ln in imitators.drop_duplicates(["run_id", "agent"], keep="last")[
            ["run_id", "agent", "lengths"]
        ].itertuples(index=False, name=None)
    }
    if res.ticks is None or not len(res.ticks):
        wanted = sorted(set(int(r) for r in ex["run_id"]))
        if not res.content or len(wanted) > max_replayed:
            return None
        return _replayed_behaviours(res, wanted)
    out: dict = {}
    t = res.ticks
    last = t.groupby(["run_id", "agent"])["exposure"].transform("max")
    t = t[t["exposure"] == last].sort_values(["run_id", "agent", "tick"])
    for (run_id, agent), rows in t.groupby(["run_id", "agent"], sort=False):
        if (run_id, agent) in lengths:
            out.setdefault(int(run_id), []).append(
                (lengths[(run_id, agent)], _parse_actions(rows["action"]))
            )
    return out


def _replayed_behaviours(res: Results, wanted: list[int]) -> dict:
    """Each imitator's last behaviour in the runs ``wanted``, replayed from the manifest."""
    sc = Scenario.model_validate(res.content)
    src = ((res.manifest or {}).get("scenario") or {}).get("path")
    if src:
        sc.set_origin(str(Path(src).resolve()))
    from ..scenario.build import build_model  # the model and Mesa: only to replay runs

    out = {}
    for spec in expand_runs(sc):
        if spec.run_id not in wanted:
            continue
        model = build_model(spec, record_ticks=False)
        result = model.run()
        roles = {s.id: s.is_demonstrator for s in model.specs}
        out[spec.run_id] = [
            (tuple(float(x) for x in L), np.asarray(a))
            for a_id, (L, a) in result.behaviours.items()
            if not roles[a_id]
        ]
    return out


@figure("study_diversity")
def study_diversity(res: Results):
    """Traditions within runs and emergent behaviours across replicates, by sweep point."""
    runs = _emergence_runs(res)
    if runs is None:
        return None
    labels = point_labels(res)
    if len(labels) > MAX_POINTS:
        return None  # a design's points: culture-sim analyse draws them per parameter
    emergent = emergent_behaviours(res)
    ncols = 3 if emergent is not None else 2
    fig, axes = new_figure(1, ncols, width=4.2 * ncols, height=3.8)
    _within_runs_panels(axes[0], axes[1], runs, labels)
    if emergent is not None:
        _across_runs_panel(axes[2], runs, labels, emergent)
    suptitle(fig, figure_title(res, "traditions and diversity"), 12)
    return fig


def _within_runs_panels(ax, axc, runs, labels: dict) -> None:
    """Each run's traditions (``ax``) and consensus (``axc``) by point, with mean intervals."""
    for k, key in enumerate(labels.values()):
        sel = runs["point"] == key
        for a, col in ((ax, "traditions"), (axc, "consensus")):
            v = runs.loc[sel, col].astype(float).to_numpy()
            a.scatter(_jitter(k, len(v)), v, s=14, color=f"C{k % 10}", alpha=0.8)
            m, lo, hi = mean_ci(v, bounds=BOUNDS[col])
            if not np.isnan(m):
                a.errorbar(
                    [k + 0.3],
                    [m],
                    yerr=[[m - lo], [hi - m]],
                    fmt="D",
                    ms=5,
                    color="black",
                    capsize=3,
                )
    for a, what in (
        (ax, "traditions in the last exposure"),
        (axc, "consensus (share in largest class)"),
    ):
        a.set_xticks(range(len(labels)), list(labels.values()), rotation=20, fontsize=8)
        a.set_title(what, fontsize=9)
        a.grid(axis="y", alpha=0.3)
    axc.set_ylim(0, 1.05)


def _across_runs_panel(axr, runs, labels: dict, emergent: dict) -> None:
    """The distinct emergent behaviours over each point's runs, and their Gini-Simpson."""
    behaviours, simpson = [], []
    for key in labels.values():
        ids = runs.loc[runs["point"] == key, "run_id"].astype(int)
        d = measures.diversity_over_runs([emergent.get(int(i), []) for i in ids])
        behaviours.append(d["behaviours"] or 0)
        simpson.append(d["diversity_simpson"] if d["diversity_simpson"] is not None else np.nan)
    x = np.arange(len(labels))
    axr.bar(x - 0.2, behaviours, 0.4, color="C0", label="distinct emergent behaviours")
    axr.set_ylabel("distinct emergent behaviours over runs")
    axs = axr.twinx()
    axs.bar(x + 0.2, simpson, 0.4, color="C1", label="Gini-Simpson over runs")
    axs.set_ylim(0, 1.05)
    axs.set_ylabel("Gini-Simpson diversity over runs")
    axr.set_xticks(x, list(labels.values()), rotation=20, fontsize=8)
    axr.set_title("across replicates (dominant behaviour of each run)", fontsize=9)
    h1, l1 = axr.get_legend_handles_labels()
    h2, l2 = axs.get_legend_handles_labels()
    axr.legend(
        h1 + h2,
        l1 + l2,
        fontsize=7,
        loc="upper center",
        bbox_to_anchor=(0.5, -0.18),
        ncol=2,
        frameon=False,
    )


def _bands_by_exposure(per_run, res: Results, column: str):
    """Long table ``point, exposure, mean, lo, hi, n`` of ``column`` over the runs of ``per_run``.

    ``per_run`` has one row per run and exposure (with the swept parameters' columns).
    """
    per_run["point"] = res.labels_of(per_run)
    rows = []
    for (point, e), g in per_run.groupby(["point", "exposure"], sort=False):
        m, lo, hi = mean_ci(g[column])
        rows.append(
            {"point": point, "exposure": int(e), "mean": m, "lo": lo, "hi": hi, "n": len(g)}
        )
    return pd.DataFrame(rows)


def _plot_bands(ax, res: Results, table, fmt: str, **style) -> None:
    """One mean curve and its 95 % band per sweep point of a :func:`_bands_by_exposure` table."""
    for k, name in enumerate(point_labels(res).values()):
        t = table[table["point"] == name].sort_values("exposure")
        color = f"C{k % 10}"
        ax.plot(t["exposure"], t["mean"], fmt, color=color, label=name, **style)
        ax.fill_between(t["exposure"], t["lo"], t["hi"], color=color, alpha=0.2, lw=0)


def majority_by_exposure(res: Results):
    """Long table ``point, exposure, mean, lo, hi, n`` of ``majority_share`` over runs."""
    df = res.exposures
    if "majority_share" not in df.columns or df["majority_share"].isna().all():
        return None
    per_run = df.groupby(["run_id", "exposure"], sort=True).first().reset_index()
    return _bands_by_exposure(per_run, res, "majority_share")


@figure("study_majority")
def study_majority(res: Results):
    """``majority_share`` by exposure, mean and 95 % band per sweep point (populations)."""
    if (res.exposures["role"] == "imitator").sum() == 0 or res.exposures["agent"].nunique() < 4:
        return None
    table = majority_by_exposure(res)
    if table is None:
        return None
    fig, ax = new_figure(1, 1, width=6.5, height=4)
    _plot_bands(ax, res, table, "-")
    ax.set_xlabel("exposure")
    ax.set_ylabel("majority_share (imitators in the largest class)")
    ax.set_ylim(0, 1.05)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    n = int(table["n"].min())
    suptitle(fig, figure_title(res, f"majority share (mean and 95% CI over {n} runs)"), 12)
    return fig


#: A behaviour reproduces its origin when this share of its ticks repeat the origin's actions.
SPREAD_IDENTITY = 0.95


def spread_by_exposure(res: Results):
    """Long table ``point, exposure, mean, lo, hi, n``: share of imitators reproducing the origin.

    An imitator reproduces its origin in an exposure when ``action_identity_to_origin >=``
    :data:`SPREAD_IDENTITY`; the share is over the run's imitators.
    """
    df = res.exposures
    df = df[df["role"] == "imitator"]
    if df.empty or df["action_identity_to_origin"].isna().all():
        return None
    df = df.assign(spread=(df["action_identity_to_origin"].astype(float) >= SPREAD_IDENTITY))
    per_run = df.groupby(["run_id", "exposure"]).agg(
        spread=("spread", "mean"), **{p: (p, "first") for p in res.swept}
    )
    per_run = per_run.reset_index()
    return _bands_by_exposure(per_run, res, "spread")


@figure("study_spread")
def study_spread(res: Results):
    """Share of imitators reproducing the demonstrator, by exposure, per sweep point."""
    ex = res.exposures
    demos = ex[ex["role"] == "demonstrator"].groupby("run_id")["agent"].nunique()
    if len(demos) == 0 or demos.max() != 1:
        return None  # one demonstrator per run: its spread
    if ex["agent"].nunique() < 4:
        return None
    table = spread_by_exposure(res)
    if table is None:
        return None
    fig, ax = new_figure(1, 1, width=6.5, height=4)
    _plot_bands(ax, res, table, "-o", ms=3)
    ax.set_xlabel("exposure")
    ax.set_ylabel(f"imitators reproducing the origin (identity >= {SPREAD_IDENTITY})")
    ax.set_ylim(0, 1.05)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    suptitle(
        fig, figure_title(res, f"spread (mean and 95% CI over {int(table['n'].min())} runs)"), 12
    )
    return fig
