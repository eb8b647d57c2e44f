"""Arm and trace primitives for pictures redrawn every tick: many arms in one Axes, fast.

The same signatures as :mod:`culture_sim.plots` (``draw_workspace``, ``draw_arm``,
``draw_trace``, ``draw_traces``) plus ``at=`` (where the arm's base is drawn), so the page can
draw all its arms in one Axes (one Axes per arm costs more than the drawing); lines are
``LineCollection`` s, since ``Axes.plot``'s per-call set-up dominates a picture of a few dozen
lines. Meant to be merged into :mod:`culture_sim.plots` (one way to draw an arm); the graph is
drawn with :func:`culture_sim.plots.draw_graph` already. No Solara, no pyplot.

Typical use::

    fig = Figure(figsize=(3, 3))
    ax = fig.subplots()
    draw_workspace(ax, reach=60)
    draw_traces(ax, [older_points, newer_points], color="C0")
    draw_arm(ax, [20, 20, 20], [30, 350, 20])
"""

from __future__ import annotations

from collections.abc import Sequence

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
