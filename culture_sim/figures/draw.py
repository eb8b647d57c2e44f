"""Drawing primitives on any matplotlib Axes: arms, traces, the observation graph, colours.

Plain data in, nothing returned; no pyplot, so they are safe off the main thread and in the
browser view: :func:`draw_workspace`, :func:`draw_arm` (an arm in a pose),
:func:`draw_trace` / :func:`draw_traces` (paint traces), :func:`graph_layout` and
:func:`draw_graph` (the observation graph, an arrow ``u -> v`` for *v observes u*, i.e. the
direction of transmission); the colours of agents (:func:`agent_color`) and of behaviour
classes (:func:`class_color`).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence

import networkx as nx
import numpy as np

from ..rabit.arm import forward_kinematics

__all__ = [
    "MAX_NAMED_NODES",
    "PALETTE",
    "CLASS_COLORS",
    "UNCLASSED_COLOR",
    "agent_color",
    "class_color",
    "draw_workspace",
    "draw_arm",
    "draw_trace",
    "draw_traces",
    "graph_layout",
    "draw_graph",
]

#: Graphs of at most this many nodes are drawn with the nodes' names.
MAX_NAMED_NODES = 100
PALETTE = [
    "#1f77b4",
    "#ff7f0e",
    "#2ca02c",
    "#d62728",
    "#9467bd",
    "#8c564b",
    "#e377c2",
    "#7f7f7f",
    "#bcbd22",
    "#17becf",
]


def agent_color(k: int) -> str:
    """The k-th colour of the palette (cycling)."""
    return PALETTE[k % len(PALETTE)]


#: Colours of the largest behaviour classes, in order of size (the palette without its grey).
CLASS_COLORS = [c for c in PALETTE if c != "#7f7f7f"]
#: Colour of an agent with no recorded behaviour yet, or outside the largest classes.
UNCLASSED_COLOR = "#b0b0b0"


def class_color(label: int | None) -> str:
    """Colour of behaviour class ``label`` (0 = largest); grey for ``None``/-1 or beyond."""
    if label is None or label < 0 or label >= len(CLASS_COLORS):
        return UNCLASSED_COLOR
    return CLASS_COLORS[label]


# Lines are LineCollections rather than Axes.plot: plot's per-call set-up dominates pictures
# redrawn every tick in the browser view. ``at`` is where an arm's base is drawn, so many arms
# can share one Axes.
def draw_workspace(
    ax, reach: float, *, margin: float = 1.08, at=(0.0, 0.0), limits: bool = True
) -> None:
    """The reach circle of an arm of total length ``reach`` based at ``at``.

    With ``limits``, also a square, equal-aspect view of it (one arm per Axes).
    """
    from matplotlib.patches import Circle  # matplotlib only to draw

    r = float(reach) * margin
    ax.add_patch(Circle(at, reach, fill=False, ls=":", lw=0.6, color="0.75"))
    if not limits:
        return
    ax.set_xlim(-r, r)
    ax.set_ylim(-r, r)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])


def draw_arm(
    ax,
    lengths: Sequence[float],
    state: Sequence[float],
    *,
    color="0.2",
    linewidth: float = 2.0,
    joint_size: float = 12,
    alpha: float = 1.0,
    at=(0.0, 0.0),
) -> None:
    """The arm with ``lengths`` posed in ``state`` (degrees): base at ``at``, tip in red."""
    from matplotlib.collections import LineCollection  # matplotlib only to draw
    from matplotlib.colors import to_rgba

    pts = np.vstack([[0.0, 0.0], forward_kinematics(lengths, state)]) + np.asarray(at, float)
    ax.add_collection(
        LineCollection(
            [pts], colors=[to_rgba(color, alpha)], linewidths=linewidth, capstyle="round", zorder=4
        )
    )
    ax.scatter(pts[:-1, 0], pts[:-1, 1], s=joint_size, color=color, alpha=alpha, zorder=5)
    ax.scatter(pts[-1:, 0], pts[-1:, 1], s=joint_size * 1.5, color="#d62728", alpha=alpha, zorder=6)


def draw_trace(
    ax,
    points,
    *,
    color="C0",
    alpha: float = 1.0,
    linewidth: float = 1.3,
    label: str | None = None,
    at=(0.0, 0.0),
) -> None:
    """One paint trace: tip positions ``(k, 2)`` joined in order (start marked by a dot)."""
    draw_traces(
        ax, [points], color=color, oldest_alpha=alpha, linewidth=linewidth, label=label, at=at
    )


def draw_traces(
    ax,
    traces: Sequence,
    *,
    color="C0",
    oldest_alpha: float = 0.15,
    linewidth: float = 1.3,
    label: str | None = None,
    at=(0.0, 0.0),
) -> None:
    """Several traces, oldest first; older ones fade (as in the paper's Figs. 8-9).

    The newest is drawn with opacity 1 (``oldest_alpha`` when there is only one); the
    others' opacity rises linearly from ``oldest_alpha``. Points are in the arm's frame.
    """
    from matplotlib.collections import LineCollection  # matplotlib only to draw
    from matplotlib.colors import to_rgba

    shift = np.asarray(at, dtype=float)
    lines = [np.asarray(p, dtype=float).reshape(-1, 2) + shift for p in traces]
    keep = [j for j, p in enumerate(lines) if len(p) >= 1]
    if not keep:
        return
    k = len(lines)
    alphas = [
        oldest_alpha
        if k == 1
        else 1.0
        if j == k - 1
        else oldest_alpha + (1 - oldest_alpha) * j / (k - 1)
        for j in keep
    ]
    widths = [linewidth if j == k - 1 else linewidth * 0.8 for j in keep]
    ax.add_collection(
        LineCollection(
            [lines[j] for j in keep],
            linewidths=widths,
            zorder=3,
            colors=[to_rgba(color, a) for a in alphas],
            label=label,
        )
    )
    newest = lines[keep[-1]]
    ax.scatter(newest[:1, 0], newest[:1, 1], s=9, color=color, alpha=alphas[-1], zorder=3)


def graph_layout(
    graph,
    generations: Mapping | None = None,
    *,
    seed: int = 0,
    spring_limit: int = 300,
    spring: Callable | None = None,
) -> dict:
    """Node positions, computed once per graph and cheaply for large ones.

    Columns by generation for DAGs whose nodes all have one, a seeded spring layout up to
    ``spring_limit`` nodes, else a circle in node order (linear time). ``spring(graph,
    seed)`` replaces networkx's spring layout (e.g.
    :meth:`~culture_sim.figures.results.Results.spring_positions`, which keeps it for the
    other figures of the same graph).
    """
    nodes = list(graph.nodes)
    n = len(nodes)
    if n == 0:
        return {}
    if (
        generations
        and nx.is_directed_acyclic_graph(graph)
        and all(generations.get(v) is not None for v in nodes)
        and n <= 5000
    ):
        cols: dict[int, list] = {}
        for v in nodes:
            cols.setdefault(int(generations[v]), []).append(v)
        pos = {}
        for g, members in cols.items():
            ys = np.linspace(0.5, -0.5, len(members)) if len(members) > 1 else [0.0]
            pos.update(
                {v: np.array([float(g), float(y)]) for v, y in zip(members, ys, strict=True)}
            )
        return pos
    if n <= spring_limit:
        if spring is not None:
            return spring(graph, seed)
        return nx.spring_layout(graph.to_undirected(as_view=True), seed=seed)
    angles = 2 * np.pi * np.arange(n) / n
    return {v: np.array([np.cos(a), np.sin(a)]) for v, a in zip(nodes, angles, strict=True)}


def draw_graph(
    ax,
    graph,
    pos: Mapping,
    *,
    node_colors: Mapping | None = None,
    edge_colors: Mapping | None = None,
    edge_widths: Mapping | None = None,
    labels: bool | None = None,
    highlight: Sequence = (),
) -> None:
    """The observation graph: an arrow ``u -> v`` when v observes u (transmission u to v).

    Arrows are one ``quiver`` call and nodes one ``scatter``, so large graphs draw quickly.

    Args:
        ax: The Axes.
        graph: A ``networkx.DiGraph``.
        pos: ``{node: (x, y)}`` (e.g. :func:`graph_layout`).
        node_colors: ``{node: colour}`` (default grey).
        edge_colors: ``{(u, v): colour}`` (default the colour of ``u``, the source).
        edge_widths: ``{(u, v): relative width}`` (e.g. how often v attended to u).
        labels: Write node names (default: up to :data:`MAX_NAMED_NODES` nodes).
        highlight: Nodes ringed in black.
    """
    nodes = list(graph.nodes)
    _bare_axes(ax)
    if not nodes:
        return
    node_colors = node_colors or {}
    xy = np.array([pos[v] for v in nodes], dtype=float)
    span = float(np.ptp(xy, axis=0).max()) or 1.0
    size = float(np.clip(3000 / len(nodes), 4, 260))
    radius = span * 0.012 * np.sqrt(size / 60)
    edges = list(graph.edges)
    if edges:
        _draw_arrows(ax, edges, pos, node_colors, edge_colors, edge_widths, radius, len(nodes))
    _draw_nodes(ax, xy, size, [node_colors.get(v, "0.55") for v in nodes])
    marked = [v for v in highlight if v in pos]
    if marked:
        _draw_rings(ax, np.array([pos[v] for v in marked], dtype=float), size)
    if labels is None:
        labels = len(nodes) <= MAX_NAMED_NODES
    if labels:
        _draw_names(ax, nodes, xy)
    _fit_limits(ax, xy, 0.12 * span)


def _fit_limits(ax, xy: np.ndarray, pad: float) -> None:
    """The Axes' limits: the points ``xy`` and ``pad`` around them."""
    ax.set_xlim(xy[:, 0].min() - pad, xy[:, 0].max() + pad)
    ax.set_ylim(xy[:, 1].min() - pad, xy[:, 1].max() + pad)


def _bare_axes(ax) -> None:
    """Axes without ticks or frame, at equal scale (a graph's coordinates mean nothing)."""
    ax.set_xticks([])
    ax.set_yticks([])
    ax.set_aspect("equal", adjustable="box")
    for side in ax.spines.values():
        side.set_visible(False)


def _draw_nodes(ax, xy: np.ndarray, size: float, colors: list) -> None:
    """The nodes at ``xy``, one ``scatter`` call (marker size ``size``)."""
    ax.scatter(xy[:, 0], xy[:, 1], s=size, zorder=2, linewidths=0, c=colors)


def _draw_rings(ax, xy: np.ndarray, size: float) -> None:
    """Black rings around the nodes at ``xy`` (nodes drawn at marker size ``size``)."""
    ax.scatter(
        xy[:, 0],
        xy[:, 1],
        s=max(2.2 * size, 40),
        facecolors="none",
        edgecolors="black",
        linewidths=1.0,
        zorder=3,
    )


def _draw_arrows(ax, edges, pos, node_colors, edge_colors, edge_widths, radius, n_nodes) -> None:
    """The arrows of :func:`draw_graph`: one ``quiver`` call per width, ends short of the nodes."""
    from matplotlib.colors import to_rgba  # matplotlib only to draw

    src = np.array([pos[u] for u, _ in edges], dtype=float)
    dst = np.array([pos[v] for _, v in edges], dtype=float)
    d = dst - src
    length = np.hypot(d[:, 0], d[:, 1])
    unit = d / np.where(length > 0, length, 1)[:, None]
    shrink = np.minimum(radius * 1.6, 0.45 * length)[:, None]
    start, vec = src + unit * shrink, d - 2 * unit * shrink
    alpha = 0.85 if len(edges) < 2000 else 0.35
    cols = [
        to_rgba((edge_colors or {}).get(e, node_colors.get(e[0], "0.55")), alpha) for e in edges
    ]
    base = 0.005 if n_nodes < 100 else 0.0015
    widths = np.array([(edge_widths or {}).get(e, 1.0) for e in edges], dtype=float)
    if edge_widths:
        widths = 0.4 + 1.6 * widths / max(widths.max(), 1e-12)
    for w in np.unique(widths):  # quiver takes one width per call
        m = widths == w
        ax.quiver(
            start[m, 0],
            start[m, 1],
            vec[m, 0],
            vec[m, 1],
            color=[c for c, k in zip(cols, m, strict=True) if k],
            angles="xy",
            scale_units="xy",
            scale=1,
            width=base * w,
            headwidth=4,
            headlength=5,
            headaxislength=4.5,
            zorder=1,
        )


def _draw_names(ax, nodes: list, xy: np.ndarray) -> None:
    """The nodes' names above them (smaller in graphs of more than 30 nodes)."""
    small = len(nodes) > 30
    for v, (x, y) in zip(nodes, xy, strict=True):
        ax.annotate(
            str(v),
            (x, y),
            xytext=(0, 5 if small else 7),
            textcoords="offset points",
            ha="center",
            fontsize=5 if small else 7,
            zorder=4,
        )
