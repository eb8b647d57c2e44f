"""Drawing primitives on matplotlib Axes: an arm in a pose, paint traces, the observation graph.

Plain functions of plain data (lengths, states, point arrays, a DiGraph and its positions), so
the static figures of a results folder and the browser view draw the same pictures. Nothing
here imports Solara or pyplot: callers pass an ``Axes`` (from ``matplotlib.figure.Figure``,
which is safe to use off the main thread).

Typical use::

    fig = Figure(figsize=(3, 3))
    ax = fig.subplots()
    draw_workspace(ax, reach=60)
    draw_traces(ax, [older_points, newer_points], color="C0")
    draw_arm(ax, [20, 20, 20], [30, 350, 20])
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import networkx as nx
import numpy as np
from matplotlib.collections import LineCollection
from matplotlib.colors import to_rgba
from matplotlib.patches import Circle

from ..rabit.arm import forward_kinematics

__all__ = [
    "CLASS_COLORS",
    "UNCLASSED_COLOR",
    "class_color",
    "draw_arm",
    "draw_trace",
    "draw_traces",
    "draw_workspace",
    "draw_graph",
    "graph_layout",
]

#: Colours of the largest behaviour classes, in order of size (tab10 without grey).
CLASS_COLORS = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd",
                "#8c564b", "#e377c2", "#bcbd22", "#17becf"]
#: Colour of an agent with no recorded behaviour yet, or outside the largest classes.
UNCLASSED_COLOR = "#b0b0b0"


def class_color(label: int | None) -> str:
    """Colour of behaviour class ``label`` (0 = largest); grey for ``None``/-1 or beyond."""
    if label is None or label < 0 or label >= len(CLASS_COLORS):
        return UNCLASSED_COLOR
    return CLASS_COLORS[label]


def draw_workspace(ax, reach: float, *, margin: float = 1.08, at=(0.0, 0.0),
                   limits: bool = True) -> None:
    """The reach circle of an arm of total length ``reach`` based at ``at``.

    With ``limits``, also a square, equal-aspect view of it (one arm per Axes).
    """
    r = reach * margin
    ax.add_patch(Circle(at, reach, fill=False, ls=":", lw=0.6, color="0.75"))
    if not limits:
        return
    ax.set_xlim(-r, r)
    ax.set_ylim(-r, r)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])


def draw_arm(ax, lengths: Sequence[float], state: Sequence[float], *, color="0.15",
             linewidth: float = 2.2, joint_size: float = 14, at=(0.0, 0.0)) -> None:
    """The arm's segments in ``state`` (degrees), base at ``at``, joints and tip marked."""
    pts = np.vstack([[0.0, 0.0], forward_kinematics(lengths, state)]) + np.asarray(at, float)
    # collections, not ax.plot: plot's per-call set-up dominates a page redrawn every tick
    ax.add_collection(LineCollection([pts], colors=[to_rgba(color)], linewidths=linewidth,
                                     capstyle="round", zorder=4))
    ax.scatter(pts[:-1, 0], pts[:-1, 1], s=joint_size, color=color, zorder=5)
    ax.scatter(pts[-1:, 0], pts[-1:, 1], s=joint_size * 1.6, color="#d62728", zorder=6)


def draw_trace(ax, points: np.ndarray, *, color="C0", alpha: float = 1.0,
               linewidth: float = 1.4, at=(0.0, 0.0)) -> None:
    """One paint trace: the tip positions ``(k, 2)`` joined in order (shifted by ``at``)."""
    draw_traces(ax, [points], color=color, oldest_alpha=alpha, linewidth=linewidth, at=at)


def draw_traces(ax, traces: Sequence[np.ndarray], *, color="C0", oldest_alpha: float = 0.15,
                linewidth: float = 1.4, at=(0.0, 0.0)) -> None:
    """Several exposures' traces, oldest first: older ones fade (as in the paper's Figs. 8-9).

    The newest is drawn opaque; the others' opacity falls linearly to ``oldest_alpha``.
    Points are in the arm's frame; ``at`` is where its base is drawn.
    """
    shift = np.asarray(at, dtype=float)
    lines = [np.asarray(p, dtype=float).reshape(-1, 2) + shift for p in traces]
    keep = [j for j, p in enumerate(lines) if len(p) >= 2]
    if not keep:
        return
    k = len(lines)
    alphas = [1.0 if j == k - 1 else oldest_alpha + (1 - oldest_alpha) * j / (k - 1)
              for j in keep]
    widths = [linewidth if j == k - 1 else linewidth * 0.8 for j in keep]
    ax.add_collection(LineCollection([lines[j] for j in keep], linewidths=widths, zorder=3,
                                     colors=[to_rgba(color, a) for a in alphas]))


def graph_layout(graph: nx.DiGraph, generations: Mapping | None = None, *,
                 seed: int = 0, spring_limit: int = 300) -> dict:
    """Node positions computed once per graph, cheaply for large graphs.

    Chains and trees (no cycles, every node with a generation) are laid out in columns by
    generation; other graphs of at most ``spring_limit`` nodes by a seeded spring layout; larger
    ones on a circle in node order (linear time; rings and Watts-Strogatz graphs built in node
    order then show their lattice).
    """
    nodes = list(graph.nodes)
    n = len(nodes)
    if n == 0:
        return {}
    if (generations is not None and nx.is_directed_acyclic_graph(graph)
            and all(generations.get(v) is not None for v in nodes) and n <= 5000):
        cols: dict[int, list] = {}
        for v in nodes:
            cols.setdefault(int(generations[v]), []).append(v)
        pos = {}
        for g, members in cols.items():
            ys = np.linspace(0.5, -0.5, len(members)) if len(members) > 1 else [0.0]
            for v, y in zip(members, ys, strict=True):
                pos[v] = np.array([float(g), float(y)])
        return pos
    if n <= spring_limit:
        return nx.spring_layout(graph.to_undirected(as_view=True), seed=seed)
    angles = 2 * np.pi * np.arange(n) / n
    return {v: np.array([np.cos(a), np.sin(a)]) for v, a in zip(nodes, angles, strict=True)}


def draw_graph(ax, graph: nx.DiGraph, pos: Mapping, *, node_colors: Mapping | None = None,
               edge_colors: Mapping | None = None, highlight: Sequence = (),
               labels: bool | None = None) -> None:
    """The observation graph: an arrow ``u -> v`` for *v observes u* (what is transmitted).

    Arrows are one ``quiver`` call and nodes one ``scatter``, so tens of thousands of edges
    draw in well under a second (networkx's per-edge arrow patches do not scale).

    Args:
        ax: The Axes.
        graph: The observation DiGraph.
        pos: ``{node: (x, y)}``, e.g. from :func:`graph_layout`.
        node_colors: ``{node: colour}`` (default grey).
        edge_colors: ``{(u, v): colour}`` (default the colour of ``u``).
        highlight: Nodes drawn with a black ring (the arms shown in the page).
        labels: Write node names (default: for graphs of at most 30 nodes).
    """
    nodes = list(graph.nodes)
    n = len(nodes)
    ax.set_xticks([])
    ax.set_yticks([])
    for side in ax.spines.values():
        side.set_visible(False)
    if n == 0:
        return
    node_colors = node_colors or {}
    xy = np.array([pos[v] for v in nodes], dtype=float)
    span = float(np.ptp(xy, axis=0).max()) or 1.0
    size = float(np.clip(3000 / n, 4, 260))
    radius = span * 0.012 * np.sqrt(size / 60)
    edges = list(graph.edges)
    if edges:
        src = np.array([pos[u] for u, _ in edges], dtype=float)
        dst = np.array([pos[v] for _, v in edges], dtype=float)
        d = dst - src
        length = np.hypot(d[:, 0], d[:, 1])
        unit = d / np.where(length > 0, length, 1)[:, None]
        shrink = np.minimum(radius, 0.45 * length)[:, None]
        start, vec = src + unit * shrink, d - 2 * unit * shrink
        cols = [to_rgba((edge_colors or {}).get((u, v), node_colors.get(u, UNCLASSED_COLOR)),
                        0.8 if len(edges) < 2000 else 0.35) for u, v in edges]
        if len(edges) <= 20000:
            width = 0.006 if n <= 30 else 0.003 if n <= 300 else 0.0012
            ax.quiver(start[:, 0], start[:, 1], vec[:, 0], vec[:, 1], color=cols,
                      angles="xy", scale_units="xy", scale=1, width=width,
                      headwidth=4, headlength=5, headaxislength=4.5, zorder=1)
        else:  # too many to see arrowheads: lines only
            ax.add_collection(LineCollection(np.stack([start, start + vec], axis=1),
                                             colors=cols, linewidths=0.3, zorder=1))
    ax.scatter(xy[:, 0], xy[:, 1], s=size, zorder=2, linewidths=0,
               c=[node_colors.get(v, UNCLASSED_COLOR) for v in nodes])
    marked = [v for v in highlight if v in pos]
    if marked:
        hxy = np.array([pos[v] for v in marked], dtype=float)
        ax.scatter(hxy[:, 0], hxy[:, 1], s=max(size * 2.2, 40), facecolors="none",
                   edgecolors="black", linewidths=1.0, zorder=3)
    if labels is None:
        labels = n <= 30
    if labels:
        for v, (x, y) in zip(nodes, xy, strict=True):
            ax.annotate(str(v), (x, y), xytext=(0, 6), textcoords="offset points",
                        ha="center", fontsize=7, zorder=4)
    pad = 0.08 * span
    ax.set_xlim(xy[:, 0].min() - pad, xy[:, 0].max() + pad)
    ax.set_ylim(xy[:, 1].min() - pad, xy[:, 1].max() + pad)
    ax.set_aspect("equal", adjustable="box")
