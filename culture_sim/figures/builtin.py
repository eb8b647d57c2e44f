"""The built-in figures of every results folder: ``learning_curves``, ``traces``, ``network``."""

from __future__ import annotations

import textwrap

import networkx as nx
import numpy as np

from .core import figure, figure_title, new_figure, suptitle
from .draw import agent_color, draw_arm, draw_graph, draw_trace, draw_workspace, graph_layout
from .replay import graph_records, last_exposure_traces
from .results import MAX_NETWORK_NODES, Results, is_nan

__all__ = [
    "MAX_AGENT_PANELS",
    "MAX_LEGEND_POINTS",
    "MAX_LABEL_CHARS",
    "learning_curves",
    "traces",
    "network",
]

#: Agents drawn individually at most (beyond, curves are pooled over imitators).
MAX_AGENT_PANELS = 12
#: Points drawn in colour, with a legend entry, at most (the others thin and grey); with more
#: points the lowest and highest final errors are the ones in colour.
MAX_LEGEND_POINTS = 6
#: Longest line of a legend label (longer labels are wrapped, never cut), so that a legend
#: never squeezes its axes.
MAX_LABEL_CHARS = 48


def _learning_rows(res: Results):
    df = res.exposures
    df = df[(df["role"] == "imitator") & df["error"].notna()]
    e = res.learning_exposures
    if e is not None:
        df = df[df["exposure"] < e]  # leave out the generational demonstration exposure
    return df


@figure("learning_curves")
def learning_curves(res: Results):
    """Mean error per exposure of each imitator, mean and std over replicates per sweep point.

    Individual runs are drawn faint when there is one point; with several points a lower panel
    shows each point's mean over the first point's (the paper's ratio panel).
    """
    df = _learning_rows(res)
    if df.empty:
        return None
    agents = list(dict.fromkeys(df.sort_values(["run_id"])["agent"]))
    pooled = len(agents) > MAX_AGENT_PANELS
    if pooled:  # many imitators: the mean over imitators of each run
        df = df.groupby(
            ["run_id", "replicate", *res.swept, "exposure"], dropna=False, as_index=False
        )["error"].mean()
        df["agent"] = f"all {len(agents)} imitators (mean)"
        agents = [df["agent"].iloc[0]]
    points = res.points()
    shown = _shown_points(res, df, points)
    ratio = len(points) > 1
    ncols = min(len(agents), 3)
    nrows = -(-len(agents) // ncols)
    from matplotlib.figure import Figure  # matplotlib only to draw

    fig = Figure(
        figsize=(3.8 * ncols + 0.6, (2.9 + (1.3 if ratio else 0)) * nrows + 0.5),
        layout="constrained",
    )
    grid = fig.add_gridspec(
        nrows * (2 if ratio else 1), ncols, height_ratios=[3, 1.3] * nrows if ratio else None
    )
    for k, agent in enumerate(agents):
        r, c = divmod(k, ncols)
        ax = fig.add_subplot(grid[r * (2 if ratio else 1), c])
        ax_ratio = fig.add_subplot(grid[r * 2 + 1, c], sharex=ax) if ratio else None
        means = _point_curves(ax, res, df, agent if not pooled else None, points, shown)
        ax.set_title(agent if pooled else _imitator_title(res, agent), fontsize=9)
        ax.set_ylabel("mean error per exposure")
        ax.set_ylim(bottom=0)
        ax.grid(alpha=0.3)
        if k == 0:
            _points_legend(ax, len(points) - len(shown))
        if ratio:
            _ratio_panel(ax_ratio, means, shown)
        else:
            ax.set_xlabel("exposure")
    suptitle(fig, figure_title(res, "learning curves (mean ± std over replicates)"), fontsize=10)
    return fig


def _imitator_title(res: Results, agent: str) -> str:
    """An imitator's panel title: its name, arm, and generation when it has one."""
    meta = res.exposures[res.exposures["agent"] == agent].iloc[0]
    title = f"{agent} [{meta['lengths']}]"
    if not is_nan(meta.get("generation", np.nan)):
        title += f", generation {int(meta['generation'])}"
    return title


def _points_legend(ax, others: int) -> None:
    """The legend of the points drawn on ``ax``, with a faint line for ``others`` not named."""
    handles, texts = ax.get_legend_handles_labels()
    if others > 0:
        from matplotlib.lines import Line2D  # matplotlib only to draw

        handles.append(Line2D([], [], color="0.7", lw=0.6))
        texts.append(f"{others} other points")
    ax.legend(handles, texts, fontsize=6 if len(handles) > 3 else 7, loc="upper right")


def _point_curves(ax, res: Results, df, agent, points: list, shown: list[int]) -> list:
    """Each point's mean curve of ``agent``'s rows of ``df`` (``None``: all rows) on ``ax``.

    The points in ``shown`` get a colour, a band of one standard deviation and a legend entry
    (and, with one point, each run faint); the others a thin grey line. Returns each point's
    mean (``None`` where it has no rows, or is not shown, but for the first point).
    """
    means = []
    for j, key in enumerate(points):
        sub = res.of_point(key, df)
        sub = sub[sub["agent"] == agent] if agent is not None else sub
        if sub.empty:
            means.append(None)
            continue
        table = sub.pivot_table(index="exposure", columns="run_id", values="error")
        mean, std = table.mean(axis=1), table.std(axis=1, ddof=0)
        if j not in shown:  # one of many points: a thin grey line, no band, no legend
            ax.plot(mean.index, mean.values, color="0.7", lw=0.6, alpha=0.6, zorder=1)
            means.append(None if j else mean)
            continue
        color = agent_color(shown.index(j))
        if len(points) == 1:
            for col in table.columns:
                ax.plot(table.index, table[col], color=color, alpha=0.15, lw=0.7)
        label = textwrap.fill(f"{res.point_label(key)} (n={table.shape[1]})", MAX_LABEL_CHARS)
        ax.plot(mean.index, mean.values, color=color, lw=1.8, label=label, zorder=3)
        # the band stays inside the error's bounds: an error is never below 0
        low = np.maximum((mean - std).values, 0.0)
        ax.fill_between(mean.index, low, (mean + std).values, color=color, alpha=0.2, lw=0)
        means.append(mean)
    return means


def _ratio_panel(ax, means: list, shown: list[int]) -> None:
    """Each shown point's mean over the first point's (the paper's ratio panel)."""
    base = means[0]
    for j, m in enumerate(means[1:], 1):
        if m is None or base is None:
            continue
        q = (m / base.replace(0, np.nan)).dropna()
        ax.plot(q.index, q.values, color=agent_color(shown.index(j)), lw=1.4)
    ax.axhline(1.0, color="0.4", lw=0.8, ls="--")
    ax.set_ylabel("ratio to\nfirst point", fontsize=8)
    ax.set_xlabel("exposure")
    ax.grid(alpha=0.3)


def _shown_points(res: Results, df, points: list) -> list[int]:
    """Indices of the points drawn in colour: all of few, else the first and the extremes.

    With more than :data:`MAX_LEGEND_POINTS` points: the first point (the ratio panel's
    reference) and the points of lowest and highest mean error in the last exposure.
    """
    if len(points) <= MAX_LEGEND_POINTS:
        return list(range(len(points)))
    last = df[df["exposure"] == df["exposure"].max()]
    final = [float(res.of_point(key, last)["error"].mean()) for key in points]
    order = [
        j for j in np.argsort(final, kind="stable").tolist() if j != 0 and not is_nan(final[j])
    ]
    k = (MAX_LEGEND_POINTS - 1) // 2
    picked = [0] + order[:k] + order[len(order) - (MAX_LEGEND_POINTS - 1 - k) :]
    return list(dict.fromkeys(picked))


@figure("traces")
def traces(res: Results):
    """The paint trace of each agent's last exposure in the first run (demonstrators first)."""
    got = last_exposure_traces(res)
    if not got or not got[1]:
        return None
    run_id, tr = got
    meta = res.exposures[res.exposures["run_id"] == run_id].drop_duplicates("agent")
    order = sorted(
        tr,
        key=lambda a: (
            0 if (meta.loc[meta["agent"] == a, "role"] == "demonstrator").any() else 1,
            _generation(meta, a),
            a,
        ),
    )
    order = order[:MAX_AGENT_PANELS]
    ncols = min(len(order), 4)
    nrows = -(-len(order) // ncols)
    fig, axes = new_figure(
        nrows, ncols, width=3.0 * ncols + 0.4, height=3.1 * nrows + 0.4, squeeze=False
    )
    for ax in axes.ravel()[len(order) :]:
        ax.set_visible(False)
    for k, agent in enumerate(order):
        ax = axes.ravel()[k]
        ln, pts, state = tr[agent]
        draw_workspace(ax, sum(ln))
        draw_trace(ax, pts, color=agent_color(k))
        draw_arm(ax, ln, state, alpha=0.6)
        m = meta[meta["agent"] == agent].iloc[0]
        ax.set_title(f"{agent} ({m['role']}, {m['lengths']})", fontsize=8)
    suptitle(fig, figure_title(res, f"traces of the last exposure, run {run_id}"), fontsize=10)
    return fig


def _generation(meta, agent) -> float:
    g = meta.loc[meta["agent"] == agent, "generation"]
    return float(g.iloc[0]) if len(g) and not is_nan(g.iloc[0]) else 1e9


@figure("network")
def network(res: Results):
    """The observation graph of the first run, arrows in the direction of transmission.

    An arrow ``u -> v`` means v observes u; widths show how often v attended to u, colours the
    joint count; demonstrators are ringed.
    """
    run_id = int(res.exposures["run_id"].min())
    first, graph = graph_records(res)
    if graph is None:
        graph = _attended_graph(first)
    counts = first.dropna(subset=["model"]).groupby(["model", "agent"]).size()
    widths = {(u, v): float(counts.get((u, v), 0)) + 0.5 for u, v in graph.edges}
    meta = first.drop_duplicates("agent").set_index("agent")
    joints = sorted(meta["n_joints"].unique())
    jcolor = {j: agent_color(k) for k, j in enumerate(joints)}
    colors = {a: jcolor[meta.loc[a, "n_joints"]] for a in graph.nodes if a in meta.index}
    demos = [a for a in graph.nodes if a in meta.index and meta.loc[a, "role"] == "demonstrator"]
    gens = {
        a: (None if is_nan(meta.loc[a, "generation"]) else int(meta.loc[a, "generation"]))
        for a in graph.nodes
        if a in meta.index
    }
    pos = graph_layout(graph, gens, spring=res.spring_positions)
    xy = np.array(list(pos.values()), dtype=float).reshape(-1, 2)
    extent = np.ptp(xy, axis=0) if len(xy) else np.ones(2)
    flat = extent[1] < 0.25 * max(extent[0], 1e-9)  # a chain laid out in a row
    named = MAX_NETWORK_NODES >= graph.number_of_nodes() > 30  # names: a larger drawing
    width, height = (7.0, 2.6) if flat else (9.0, 7.5) if named else (6.0, 5.0)
    fig, ax = new_figure(width=width, height=height)
    draw_graph(ax, graph, pos, node_colors=colors, edge_widths=widths, highlight=demos)
    _joints_legend(ax, jcolor, bool(demos))
    what = f"observation graph, run {run_id} (arrow u -> v: v observes u)"
    if res.sample is not None:
        what += (
            f";\nthe {graph.number_of_nodes():,} arms nearest the demonstrators "
            f"(of {res.sample['of']:,}), arrows: who attended to whom"
        )
    ax.set_title(figure_title(res, what, sampled=False), fontsize=9)
    return fig


def _attended_graph(first) -> nx.DiGraph:
    """Who attended to whom in a run's exposure records (``u -> v``: v watched u)."""
    graph = nx.DiGraph()
    graph.add_nodes_from(first["agent"].unique())
    graph.add_edges_from(
        (m, a)
        for a, m in zip(first["agent"], first["model"], strict=True)
        if isinstance(m, str) and m and m != "nan"
    )
    return graph


def _joints_legend(ax, jcolor: dict, demonstrators: bool) -> None:
    """The legend of a graph's node colours (``{joints: colour}``), and of its rings."""
    from matplotlib.lines import Line2D  # matplotlib only to draw

    handles = [
        Line2D([], [], ls="", marker="o", color=c, label=f"{j} joints") for j, c in jcolor.items()
    ]
    if demonstrators:
        handles.append(
            Line2D([], [], ls="", marker="o", mfc="none", mec="black", label="demonstrator")
        )
    ax.legend(
        handles=handles, fontsize=7, loc="upper left", bbox_to_anchor=(1.0, 1.0), frameon=False
    )
