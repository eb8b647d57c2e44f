"""Figures of a diffusion (``diffusion.csv``, ``fidelity_by_distance.csv``, exposures).

- ``diffusion_graph``: the first run's observation graph, nodes coloured by the exposure at
  which each imitator acquired a seeded tradition (left) and by its final tradition (right).
  Above :data:`MAX_NODES` nodes a random sample of nodes is drawn (demonstrators always), and
  the title says so.
- ``diffusion_curves``: per seeded tradition (and sweep point), the share of reachable
  imitators performing it per exposure: the mean over replicates with a band of one standard
  deviation, clipped to ``[0, 1]`` (a share cannot leave it).
- ``fidelity_distance``: fidelity to the origin at the final exposure against distance from
  the nearest demonstrator, mean over replicates with the same band.
"""

from __future__ import annotations

import networkx as nx
import numpy as np
from matplotlib import colormaps
from matplotlib.cm import ScalarMappable
from matplotlib.colors import Normalize
from matplotlib.lines import Line2D

from ..batch.frames import read_table
from .core import figure, figure_title, new_figure, suptitle
from .draw import MAX_NAMED_NODES, agent_color, draw_graph
from .replay import graph_records
from .results import Results

__all__ = ["MAX_NODES", "diffusion_graph", "diffusion_curves", "fidelity_distance"]

#: Largest graph drawn whole; larger ones are sampled.
MAX_NODES = 1500


def _table(res: Results, name: str):
    """A diffusion table of the folder, CSV or Parquet (``None`` when missing or empty)."""
    try:
        df = read_table(res.out_dir, name)
    except FileNotFoundError:
        return None
    return df if len(df) else None


def _groups(res: Results, df):
    """``[(label, rows)]`` per sweep point (one group without a sweep)."""
    if not res.swept or not set(res.swept) <= set(df.columns):
        return [("", df)]
    labels = res.labels_of(df)
    return list(df.assign(_point=labels).groupby("_point", sort=False))


def _band(ax, x, values, color, label):
    """Mean line and a one-sd band clipped to [0, 1] over the rows of ``values``."""
    m = np.nanmean(values, axis=0)
    sd = np.nanstd(values, axis=0) if len(values) > 1 else np.zeros_like(m)
    ax.plot(x, m, color=color, lw=1.6, label=label)
    ax.fill_between(x, np.clip(m - sd, 0, 1), np.clip(m + sd, 0, 1), color=color, alpha=0.2)


@figure("diffusion_curves")
def diffusion_curves(res: Results):
    """Share of reachable imitators performing each seeded tradition, per exposure."""
    df = _table(res, "diffusion")
    if df is None:
        return None
    groups = _groups(res, df)
    fig, axes = new_figure(1, len(groups), squeeze=False, sharey=True, width=4.6 * len(groups) + 1)
    for ax, (label, rows) in zip(axes[0], groups, strict=True):
        for k, (trad, t_rows) in enumerate(rows.groupby("tradition", sort=False)):
            wide = t_rows.pivot_table(index="run_id", columns="exposure", values="share")
            _band(ax, wide.columns.to_numpy(), wide.to_numpy(float), agent_color(k), f"{trad}")
        n = rows["run_id"].nunique()
        ax.set_title(f"{label} ({n} runs)" if label else f"{n} runs", fontsize=8)
        ax.set_xlabel("exposure")
        ax.set_ylim(-0.02, 1.02)
        ax.legend(title="tradition", fontsize=7, title_fontsize=7, frameon=False)
    axes[0][0].set_ylabel("share of reachable imitators")
    suptitle(fig, figure_title(res, "diffusion: mean share, band +-1 sd within [0, 1]"), fontsize=9)
    return fig


@figure("fidelity_distance")
def fidelity_distance(res: Results):
    """Fidelity to the origin at the final exposure against distance from the demonstrator."""
    df = _table(res, "fidelity_by_distance")
    if df is not None and "group" in df.columns:
        df = df[df["group"] == "all"]  # every imitator (the acquirers' rows are a subset)
    if df is None or df["distance"].nunique() < 2:
        return None  # against distance: nothing to draw with one distance (e.g. one edge)
    measures = [
        ("action_identity_to_origin", "action identity"),
        ("phase_identity_to_origin", "identity at the best shift"),
        ("shape_disparity_to_origin", "shape disparity"),
        ("action_edit_distance_to_origin", "edit distance"),
    ]
    measures = [(c, n) for c, n in measures if c in df.columns and df[c].notna().any()]
    if not measures:
        return None
    groups = _groups(res, df)
    fig, axes = new_figure(1, len(measures), squeeze=False, width=3.8 * len(measures) + 1)
    for ax, (col, name) in zip(axes[0], measures, strict=True):
        for k, (label, rows) in enumerate(groups):
            wide = rows.pivot_table(index="run_id", columns="distance", values=col)
            _band(ax, wide.columns.to_numpy(), wide.to_numpy(float), agent_color(k), label or None)
        ax.set_xlabel("distance from the nearest demonstrator")
        ax.set_title(name, fontsize=9)
        ax.set_ylim(-0.02, 1.02)
    if len(groups) > 1:
        axes[0][-1].legend(fontsize=7, frameon=False)
    suptitle(
        fig,
        figure_title(res, "fidelity to the origin by distance (final exposure; band +-1 sd)"),
        9,
    )
    return fig


@figure("diffusion_graph")
def diffusion_graph(res: Results):
    """The first run's graph coloured by acquisition exposure and by final tradition."""
    ex = res.exposures
    if "acquired" not in ex.columns or "tradition" not in ex.columns:
        return None
    run_id = int(ex["run_id"].min())
    if not (ex.loc[ex["run_id"] == run_id, "role"] == "demonstrator").any():
        return None
    rows, graph = graph_records(res)  # a sampled population: the arms nearest the demonstrators
    if graph is None:
        return None
    demos = rows.loc[rows["role"] == "demonstrator", "agent"].unique().tolist()
    n = graph.number_of_nodes() if res.sample is None else res.sample["of"]
    sampled = graph.number_of_nodes() > MAX_NODES
    if sampled:  # a random sample of nodes (demonstrators kept), seeded by the run
        rng = np.random.default_rng(int(rows["seed"].iloc[0]))
        others = [v for v in graph.nodes if v not in set(demos)]
        keep = set(demos) | set(rng.choice(others, MAX_NODES - len(demos), replace=False))
        graph = graph.subgraph(keep).copy()
    pos = (
        res.spring_positions(graph)  # the network figure's, when it drew the same graph
        if graph.number_of_nodes() <= 300
        else nx.circular_layout(graph)
    )
    named = MAX_NAMED_NODES >= graph.number_of_nodes() > 30  # names: a larger drawing
    fig, axes = new_figure(1, 2, width=15.0 if named else 10.0, height=7.0 if named else 4.8)
    _acquisition_panel(axes[0], fig, rows, graph, pos, demos)
    _tradition_panel(axes[1], rows, graph, pos, demos)
    note = f" (a random sample of {graph.number_of_nodes()} of {n} nodes)" if sampled else ""
    if res.sample is not None:
        note = f" (the {graph.number_of_nodes()} arms nearest the demonstrators, of {n:,})"
    suptitle(fig, figure_title(res, f"diffusion over the graph, run {run_id}{note}", sampled=False))
    return fig


def _acquisition_panel(ax, fig, rows, graph, pos, demos: list) -> None:
    """The graph coloured by the exposure in which each imitator first acquired a tradition."""
    acq = rows[(rows["role"] == "imitator") & (rows["acquired"].astype(str) == "True")]
    first = acq.groupby("agent")["exposure"].min().to_dict()
    cmap, norm = colormaps["viridis"], Normalize(0, max(int(rows["exposure"].max()), 1))
    when = {
        v: ("black" if v in demos else (cmap(norm(first[v])) if v in first else "0.85"))
        for v in graph.nodes
    }
    draw_graph(ax, graph, pos, node_colors=when, highlight=demos)
    fig.colorbar(
        ScalarMappable(norm=norm, cmap=cmap), ax=ax, shrink=0.7, label="acquisition exposure"
    )
    ax.set_title("acquisition exposure (grey: never; ringed: demonstrators)", fontsize=8)


def _tradition_panel(ax, rows, graph, pos, demos: list) -> None:
    """The graph coloured by each arm's tradition in its last exposure."""
    last = rows[rows["exposure"] == rows.groupby("agent")["exposure"].transform("max")]
    final = dict(zip(last["agent"], last["tradition"], strict=True))
    seeded = list(dict.fromkeys(rows.loc[rows["role"] == "demonstrator", "tradition"]))
    tcol = {t: agent_color(k) for k, t in enumerate(seeded)}
    what = {v: tcol.get(final.get(v), "0.85") for v in graph.nodes}
    draw_graph(ax, graph, pos, node_colors=what, highlight=demos)
    handles = [Line2D([], [], ls="", marker="o", color=c, label=t) for t, c in tcol.items()]
    handles.append(Line2D([], [], ls="", marker="o", color="0.85", label="none (emergent)"))
    ax.legend(
        handles=handles,
        fontsize=7,
        title="final tradition",
        frameon=False,
        loc="upper left",
        bbox_to_anchor=(1.0, 1.0),
    )
    ax.set_title("final tradition", fontsize=8)
