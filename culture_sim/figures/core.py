"""Figures: drawing primitives on any matplotlib Axes, and the figures of a results folder.

Drawing primitives (plain data in, nothing returned; no pyplot, so they are safe off the main
thread and in the browser view): :func:`draw_workspace`, :func:`draw_arm` (an arm in a pose),
:func:`draw_trace` / :func:`draw_traces` (paint traces), :func:`graph_layout` and
:func:`draw_graph` (the observation graph, an arrow ``u -> v`` for *v observes u*, i.e. the
direction of transmission).

Results-folder figures are registered functions. :func:`plot_results` loads the tables of a
folder once into a :class:`Results` (pandas DataFrames of ``exposures.csv``, ``runs.csv``,
``ticks.csv`` if present, plus ``manifest.json``) and calls every registered figure; each
returns a ``matplotlib.figure.Figure`` or ``None`` when it does not apply, and is saved as
``figures/<name>.png``. Built in here: ``learning_curves``, ``traces``, ``network``.

Adding a figure from another module (studies, the paper's figures)::

    from culture_sim.figures.core import figure, new_figure

    @figure("looseness_ratio")
    def looseness_ratio(results):            # results: culture_sim.figures.core.Results
        if "alice.looseness" not in results.swept:
            return None                      # not applicable to this folder
        fig, ax = new_figure()
        ...                                  # draw from results.exposures (a DataFrame)
        return fig

A figure is drawn when its module has been imported. ``plot_results`` imports the modules
listed in :data:`FIGURE_MODULES` (add yours there: a one-line edit) before drawing. A figure
that raises is reported and skipped; the others are still drawn.

Traces: drawn from ``ticks.csv`` when the run wrote it (``output.ticks: true``); otherwise the
first run is *replayed* from the manifest's resolved scenario with its seed (runs are
deterministic, so the replay is that run) and only its last exposures are drawn.
"""

from __future__ import annotations

import concurrent.futures as cf
import importlib
import multiprocessing
import sys
import textwrap
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..batch.safe_io import subfolder, write_atomic

__all__ = [
    "FIGURES",
    "FIGURE_MODULES",
    "Results",
    "figure",
    "new_figure",
    "load_results",
    "plot_results",
    "draw_workspace",
    "draw_arm",
    "draw_trace",
    "draw_traces",
    "graph_layout",
    "class_color",
    "CLASS_COLORS",
    "UNCLASSED_COLOR",
    "draw_graph",
    "agent_color",
    "last_exposure_traces",
    "graph_records",
    "png_bytes",
]

#: Registered results-folder figures, name -> function(results) -> Figure | None.
FIGURES: dict[str, Callable] = {}
#: Modules imported by :func:`plot_results` so that their ``@figure`` functions register.
FIGURE_MODULES: list[str] = [
    "culture_sim.figures.study",
    "culture_sim.figures.paper",
    "culture_sim.figures.diffusion",
]
#: Agents drawn individually at most (beyond, curves are pooled over imitators).
MAX_AGENT_PANELS = 12
#: Resolution of the results figures (dots per inch).
FIGURE_DPI = 120
#: Arms the figures of a larger population are drawn from: a seeded random sample of this
#: many (the demonstrators always among them), so that figures cost the same at any size
#: (the scenario's ``output.figure_arms`` and ``output.figure_seed`` change both).
FIGURE_ARMS = 1000
#: Seed of that sample.
FIGURE_SEED = 0
#: Nodes of the observation graph drawn at most: beyond, the demonstrators and the arms
#: nearest them (breadth first over who attended to whom).
MAX_NETWORK_NODES = 300
#: Largest run replayed to draw its traces when ticks.csv was not written (agents x ticks).
MAX_REPLAY_AGENT_TICKS = 500_000
#: Points drawn in colour, with a legend entry, at most (the others thin and grey); with more
#: points the lowest and highest final errors are the ones in colour.
MAX_LEGEND_POINTS = 6
#: Longest line of a legend label (longer labels are wrapped, never cut), so that a legend
#: never squeezes its axes.
MAX_LABEL_CHARS = 48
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


def figure(name: str):
    """Register ``fn(results) -> Figure | None`` as the results figure ``figures/name.png``.

    Args:
        name: The file's name, without ``.png``.
    """
    if not name or "/" in name or name.startswith("."):
        raise ValueError(f"a figure name is a plain file name, got {name!r}")

    def register(fn):
        FIGURES[name] = fn
        return fn

    return register


def wrapped(text: str, width: float, fontsize: float) -> str:
    """``text`` wrapped into lines that fit ``width`` inches at ``fontsize`` points.

    A character of the default sans-serif font is taken as 0.6 em wide (a little more than
    its average), so that the lines fit.
    """
    chars = max(16, int(width * 72 / (0.6 * fontsize)))
    return "\n".join(textwrap.fill(line, chars) for line in text.split("\n"))


def suptitle(fig, text: str, fontsize: float = 10):
    """The figure's title, wrapped to the figure's width (a long title is never cut)."""
    return fig.suptitle(wrapped(text, fig.get_figwidth(), fontsize), fontsize=fontsize)


def new_figure(
    nrows: int = 1,
    ncols: int = 1,
    *,
    width: float | None = None,
    height: float | None = None,
    **kwargs,
):
    """A ``Figure`` (no pyplot) and its Axes, sized by the grid."""
    from matplotlib.figure import Figure

    fig = Figure(
        figsize=(width or 3.6 * ncols + 0.6, height or 2.8 * nrows + 0.6), layout="constrained"
    )
    axes = fig.subplots(nrows, ncols, **kwargs)
    return fig, axes


def agent_color(k: int) -> str:
    """The k-th colour of the palette (cycling)."""
    return PALETTE[k % len(PALETTE)]


# --- drawing primitives -----------------------------------------------------------------------
#: Colours of the largest behaviour classes, in order of size (tab10 without grey).
CLASS_COLORS = [
    "#1f77b4",
    "#ff7f0e",
    "#2ca02c",
    "#d62728",
    "#9467bd",
    "#8c564b",
    "#e377c2",
    "#bcbd22",
    "#17becf",
]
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
    from matplotlib.patches import Circle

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
    from matplotlib.collections import LineCollection
    from matplotlib.colors import to_rgba

    from ..rabit.arm import forward_kinematics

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
    from matplotlib.collections import LineCollection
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
    seed)`` replaces networkx's spring layout (e.g. :meth:`Results.spring_positions`, which
    keeps it for the other figures of the same graph).
    """
    import networkx as nx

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
    from matplotlib.colors import to_rgba

    nodes = list(graph.nodes)
    ax.set_xticks([])
    ax.set_yticks([])
    ax.set_aspect("equal", adjustable="box")
    for side in ax.spines.values():
        side.set_visible(False)
    if not nodes:
        return
    node_colors = node_colors or {}
    xy = np.array([pos[v] for v in nodes], dtype=float)
    span = float(np.ptp(xy, axis=0).max()) or 1.0
    size = float(np.clip(3000 / len(nodes), 4, 260))
    radius = span * 0.012 * np.sqrt(size / 60)
    edges = list(graph.edges)
    if edges:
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
        base = 0.005 if len(nodes) < 100 else 0.0015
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
    ax.scatter(
        xy[:, 0],
        xy[:, 1],
        s=size,
        zorder=2,
        linewidths=0,
        c=[node_colors.get(v, "0.55") for v in nodes],
    )
    marked = [v for v in highlight if v in pos]
    if marked:
        hxy = np.array([pos[v] for v in marked], dtype=float)
        ax.scatter(
            hxy[:, 0],
            hxy[:, 1],
            s=max(2.2 * size, 40),
            facecolors="none",
            edgecolors="black",
            linewidths=1.0,
            zorder=3,
        )
    if labels is None:
        labels = len(nodes) <= MAX_NAMED_NODES
    if labels:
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
    pad = 0.12 * span
    ax.set_xlim(xy[:, 0].min() - pad, xy[:, 0].max() + pad)
    ax.set_ylim(xy[:, 1].min() - pad, xy[:, 1].max() + pad)


# --- the results of a folder ------------------------------------------------------------------
@dataclass
class Results:
    """The tables of a results folder, loaded once for every figure.

    Attributes:
        out_dir: The folder.
        exposures: ``exposures.csv`` (``agent`` and ``model`` as strings).
        runs: ``runs.csv``.
        ticks: ``ticks.csv`` or ``None``.
        manifest: ``manifest.json`` or ``None``.
        sample: ``{"arms", "of", "seed"}`` when ``exposures`` holds the rows of a sample of
            the arms only (a population larger than :data:`FIGURE_ARMS`), else ``None``.
        neighbourhood: With a sample, the first run's rows of the demonstrators and the arms
            nearest them (:data:`MAX_NETWORK_NODES`), for the graph figures.
    """

    out_dir: Path
    exposures: object
    runs: object
    ticks: object | None = None
    manifest: dict | None = None
    points_table: object | None = None
    sample: dict | None = None
    neighbourhood: object | None = None
    _cache: dict = field(default_factory=dict, repr=False)

    @property
    def sample_note(self) -> str:
        """What the figures were drawn from, when the population was sampled (else "")."""
        if not self.sample:
            return ""
        s = self.sample
        return f"{s['arms']:,} of {s['of']:,} arms (random sample, seed {s['seed']})"

    @property
    def content(self) -> dict | None:
        """The resolved scenario recorded in the manifest."""
        if not self.manifest:
            return None
        scen = self.manifest.get("scenario") or {}
        return scen.get("content") if isinstance(scen, dict) else None

    @property
    def swept(self) -> list[str]:
        """The swept and designed paths (points.csv's, else the columns before ``agent``)."""
        if self.points_table is not None:
            return [c for c in self.points_table.columns if c not in ("point_id", "label")]
        cols = list(self.exposures.columns)
        try:
            swept = cols[cols.index("seed") + 1 : cols.index("agent")]
        except ValueError:
            return []
        return [c for c in swept if c != "point_id"]

    @property
    def learning_exposures(self) -> int | None:
        """Learning exposures per generation (the scenario's ``exposures``), if known."""
        c = self.content
        return int(c["exposures"]) if c and "exposures" in c else None

    def points(self) -> list[tuple]:
        """The sweep points present, in run order (one ``()`` without a sweep)."""
        if not self.swept:
            return [()]
        df = self.exposures.sort_values("run_id")
        seen: list[tuple] = []
        for key in df[self.swept].itertuples(index=False, name=None):
            if key not in seen:
                seen.append(key)
        return seen

    def point_label(self, key: tuple) -> str:
        """The point's label: points.csv's, else :func:`~culture_sim.scenario.design.point_labels`.

        Args:
            key: The point's swept values, as :meth:`points` gives them.
        """
        if "labels" not in self._cache:
            self._cache["labels"] = self._labels()
        return self._cache["labels"].get(_key(key), "all runs")

    def labels_of(self, df) -> list[str]:
        """The point label of each row of ``df`` (a table of this folder)."""
        if not self.swept:
            return [self.point_label(())] * len(df)
        keys = df[self.swept].itertuples(index=False, name=None)
        return [self.point_label(k) for k in keys]

    def _labels(self) -> dict[tuple, str]:
        """Point (its swept values, NaN as None) -> label."""
        from ..scenario.design import point_labels

        points = self.points()
        table = self.points_table
        if table is not None and "point_id" in self.exposures and "label" in table:
            first = self.exposures.drop_duplicates("point_id")
            by_id = dict(zip(table["point_id"].astype(str), table["label"], strict=True))
            keys = first[self.swept].itertuples(index=False, name=None) if self.swept else [()]
            got = {
                _key(k): by_id.get(str(pid))
                for k, pid in zip(keys, first["point_id"], strict=False)
            }
            if all(got.get(_key(k)) is not None for k in points):
                return got
        labels = point_labels([dict(zip(self.swept, _key(k), strict=True)) for k in points])
        return dict(zip(map(_key, points), labels, strict=True))

    def spring_positions(self, graph, seed: int = 0) -> dict:
        """The seeded spring layout of ``graph`` (networkx's), kept for the next figure of it.

        The graph figures (``network``, ``diffusion_graph``) draw the same graph
        (:func:`graph_records`); its layout is the costliest part of either.
        """
        import networkx as nx

        key = ("spring", seed)
        got = self._cache.get(key)
        if got is None or got[0] is not graph:
            got = (graph, nx.spring_layout(graph.to_undirected(as_view=True), seed=seed))
            self._cache[key] = got
        return got[1]

    def of_point(self, key: tuple):
        """The exposures rows of one sweep point."""
        df = self.exposures
        for p, v in zip(self.swept, key, strict=True):
            df = df[df[p] == v] if not _isnan(v) else df[df[p].isna()]
        return df


def _key(values) -> tuple:
    """Swept values as a dictionary key: NaN (a missing value read from a table) as None."""
    return tuple(None if _isnan(v) else v for v in values)


def _isnan(v) -> bool:
    try:
        return bool(np.isnan(v))
    except TypeError:
        return False


def load_results(out_dir: str | Path) -> Results:
    """Read the tables of a results folder (of a large population: a sample of its arms).

    When ``exposures`` holds more arms than the figures draw (:data:`FIGURE_ARMS`, or the
    scenario's ``output.figure_arms``), only the rows of a seeded sample of them are read
    (:attr:`Results.sample`), and the first run's rows of the arms nearest the demonstrators
    (:attr:`Results.neighbourhood`): a first pass reads four columns, the second parses the
    chosen rows only.
    """
    import pandas as pd

    from ..batch.frames import read_table
    from ..batch.manifest import read_manifest

    out = Path(out_dir)

    def table(name: str, **kw):
        try:
            return read_table(out, name, **kw)
        except FileNotFoundError:
            return None

    manifest = read_manifest(out)
    res = Results(out, None, None, None, manifest)
    narrow = table("exposures", columns=["run_id", "agent", "model", "role"])
    if narrow is None:
        raise FileNotFoundError(f"{out} has no exposures.csv or exposures.parquet")
    chosen = _sample_arms(res, narrow)
    exposures = table("exposures", rows=None if chosen is None else chosen[0] | chosen[1])
    if chosen is not None:
        sampled, near = (m[chosen[0] | chosen[1]] for m in chosen)
        res.neighbourhood = exposures[near].reset_index(drop=True)
        exposures = exposures[sampled].reset_index(drop=True)
    runs = table("runs")
    runs = pd.DataFrame() if runs is None else runs
    ticks = table("ticks")
    points = table("points")
    if points is not None and "point_id" in exposures:
        # parameters whose values are lists or mappings live in points.csv only: join them
        # in by point_id (as categories: one copy of each value, not one per row)
        for frame in (exposures, runs):
            if "point_id" not in frame:
                continue
            for col in points.columns:
                if col not in ("point_id", "label") and col not in frame:
                    values = dict(zip(points["point_id"], points[col], strict=True))
                    frame[col] = frame["point_id"].map(values).astype("category")
    res.exposures, res.runs, res.ticks, res.points_table = exposures, runs, ticks, points
    return res


def _figure_options(res: Results) -> tuple[int, int]:
    """``(arms, seed)`` of the figures' sample: the scenario's ``output``, else the defaults."""
    opts = (res.content or {}).get("output") or {}
    arms, seed = opts.get("figure_arms"), opts.get("figure_seed")
    return int(FIGURE_ARMS if arms is None else arms), int(FIGURE_SEED if seed is None else seed)


def _sample_arms(res: Results, narrow):
    """Choose the arms the figures draw when there are more than that; set ``res.sample``.

    The demonstrators are always in the sample; the others are drawn uniformly without
    replacement. Vectorised over ``narrow`` (``run_id, agent, model, role`` of every row),
    so that what the figures cost afterwards does not depend on the population.

    Returns:
        ``None`` (every arm is drawn), or two boolean row masks over the table: the rows of
        the sampled arms, and the first run's rows of the arms nearest the demonstrators.
    """
    import pandas as pd

    arms, seed = _figure_options(res)
    agents = pd.unique(narrow["agent"])
    if len(agents) <= arms:
        return None
    demos = pd.unique(narrow.loc[narrow["role"] == "demonstrator", "agent"])
    others = np.setdiff1d(agents, demos)
    rng = np.random.default_rng(seed)
    picked = rng.choice(others, size=max(arms - len(demos), 0), replace=False)
    keep = np.concatenate([demos, picked])
    first = (narrow["run_id"] == narrow["run_id"].min()).to_numpy()
    hood = _nearest(narrow[first], demos, MAX_NETWORK_NODES)
    res.sample = {"arms": len(keep), "of": len(agents), "seed": seed}
    return narrow["agent"].isin(keep).to_numpy(), first & narrow["agent"].isin(hood).to_numpy()


def _nearest(rows, start, limit: int) -> list:
    """Up to ``limit`` arms: ``start`` then breadth first over who attended to whom.

    ``rows``: one run's exposures (``model`` attended to by ``agent``), edges taken both ways.
    """
    links = rows[["model", "agent"]].dropna().drop_duplicates()
    links = links[links["model"].astype(str) != ""]
    seen = list(dict.fromkeys(start))[:limit]
    frontier = seen
    while frontier and len(seen) < limit:
        near = links["agent"][links["model"].isin(frontier)]
        near = np.concatenate([near.to_numpy(), links["model"][links["agent"].isin(frontier)]])
        known = set(seen)
        frontier = [v for v in dict.fromkeys(near.tolist()) if v not in known][: limit - len(seen)]
        seen += frontier
    return seen


def import_figure_modules() -> None:
    """Ready matplotlib (the Agg backend) and register the figures of :data:`FIGURE_MODULES`."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.backends.backend_agg  # noqa: F401 - what _save draws on
    import matplotlib.figure  # noqa: F401 - what new_figure makes

    for mod in FIGURE_MODULES:
        importlib.import_module(mod)


def plot_results(
    out_dir: str | Path,
    names: Sequence[str] | None = None,
    *,
    processes: int = 1,
) -> list[Path]:
    """Draw every applicable registered figure into ``out_dir/figures/*.png``.

    Args:
        out_dir: A results folder (with at least ``exposures.csv``).
        names: Only these figures (default: all registered).
        processes: Draw the figures over up to this many processes forked from this one
            once the tables are loaded (where ``fork`` exists; the same files, in less time
            when cores are free); by default they are drawn here.

    Returns:
        The files written, in the order of :data:`FIGURES`.
    """
    import_figure_modules()
    results = load_results(out_dir)
    folder = Path(out_dir) / "figures"
    chosen = [n for n in FIGURES if names is None or n in names]
    processes = min(processes, len(chosen))
    if processes > 1 and "fork" in multiprocessing.get_all_start_methods():
        written = _draw_forked(results, chosen, folder, processes)
    else:
        written = [_draw(results, name, folder) for name in chosen]
    return [path for path in written if path is not None]


def _draw(results: Results, name: str, folder: Path) -> Path | None:
    """Draw and save the figure ``name``; ``None`` when it does not apply or failed."""
    try:
        fig = FIGURES[name](results)
    except Exception as e:  # noqa: BLE001 - one broken figure must not hide the others
        print(f"culture-sim: figure {name!r} failed: {type(e).__name__}: {e}", file=sys.stderr)
        return None
    if fig is None:
        return None
    subfolder(folder.parent, folder.name)  # a real folder, never a planted link
    path = folder / f"{name}.png"
    _save(fig, path)
    return path


#: What the forked drawing processes of :func:`_draw_forked` draw from (inherited, not sent).
_FORKED: tuple | None = None


def _draw_forked_one(name: str) -> Path | None:
    results, folder = _FORKED
    return _draw(results, name, folder)


def _draw_forked(results: Results, names: list[str], folder: Path, processes: int) -> list:
    """:func:`_draw` each of ``names`` in ``processes`` processes forked from this one.

    The loaded tables are inherited by the forks (not copied, not pickled); each process
    takes the next figure when it is free. A process that dies fails its figure, reported
    like a figure that raises.
    """
    global _FORKED
    _FORKED = (results, folder)
    try:
        ctx = multiprocessing.get_context("fork")
        with cf.ProcessPoolExecutor(max_workers=processes, mp_context=ctx) as pool:
            futures = [pool.submit(_draw_forked_one, name) for name in names]
            written = []
            for name, fut in zip(names, futures, strict=True):
                try:
                    written.append(fut.result())
                except BrokenProcessPool as e:  # a process died: its figures failed
                    print(
                        f"culture-sim: figure {name!r} failed: {type(e).__name__}: {e}",
                        file=sys.stderr,
                    )
                    written.append(None)
    finally:
        _FORKED = None
    return written


def _save(fig, path: Path) -> None:
    """Write ``fig`` as a PNG (:func:`png_bytes`) to ``path`` (:func:`_write_png`)."""
    _write_png(path, png_bytes(fig))


def png_bytes(fig) -> bytes:
    """``fig`` as a PNG at :data:`FIGURE_DPI`: the pixels ``savefig`` draws, for less.

    ``savefig`` draws a figure with a layout engine twice (once without rendering, to lay it
    out, then for real); drawn once at the file's resolution, the layout runs inside that
    draw and gives the same pixels. zlib level 1 instead of Pillow's default 6: the same
    image, written faster (a larger file).
    """
    import io

    import matplotlib.image
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    fig.set_dpi(FIGURE_DPI)  # before the layout: text is measured at the file's resolution
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    buf = io.BytesIO()
    matplotlib.image.imsave(
        buf, canvas.buffer_rgba(), format="png", dpi=FIGURE_DPI, pil_kwargs={"compress_level": 1}
    )
    return buf.getvalue()


def _write_png(path: Path, data: bytes) -> Path:
    """Write ``data`` to a hidden file beside ``path``, then rename it to ``path``.

    So that ``path`` is either the previous file or the whole new one; a link planted at
    either name is never written through (:func:`~culture_sim.batch.safe_io.write_atomic`).
    """
    return write_atomic(path, data, sync=False)


# --- built-in figures -------------------------------------------------------------------------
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
    from matplotlib.figure import Figure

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
        means = []
        for j, key in enumerate(points):
            sub = _pooled_point(res, df, key)
            sub = sub[sub["agent"] == agent] if not pooled else sub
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
        title = agent
        if not pooled:
            meta = res.exposures[res.exposures["agent"] == agent].iloc[0]
            title = f"{agent} [{meta['lengths']}]"
            if not _isnan(meta.get("generation", np.nan)):
                title += f", generation {int(meta['generation'])}"
        ax.set_title(title, fontsize=9)
        ax.set_ylabel("mean error per exposure")
        ax.set_ylim(bottom=0)
        ax.grid(alpha=0.3)
        if k == 0:
            handles, texts = ax.get_legend_handles_labels()
            if len(points) > len(shown):
                from matplotlib.lines import Line2D

                handles.append(Line2D([], [], color="0.7", lw=0.6))
                texts.append(f"{len(points) - len(shown)} other points")
            ax.legend(handles, texts, fontsize=6 if len(handles) > 3 else 7, loc="upper right")
        if ratio:
            base = means[0]
            for j, m in enumerate(means[1:], 1):
                if m is None or base is None:
                    continue
                q = (m / base.replace(0, np.nan)).dropna()
                ax_ratio.plot(q.index, q.values, color=agent_color(shown.index(j)), lw=1.4)
            ax_ratio.axhline(1.0, color="0.4", lw=0.8, ls="--")
            ax_ratio.set_ylabel("ratio to\nfirst point", fontsize=8)
            ax_ratio.set_xlabel("exposure")
            ax_ratio.grid(alpha=0.3)
        else:
            ax.set_xlabel("exposure")
    suptitle(fig, _title(res, "learning curves (mean ± std over replicates)"), fontsize=10)
    return fig


def _shown_points(res: Results, df, points: list) -> list[int]:
    """Indices of the points drawn in colour: all of few, else the first and the extremes.

    With more than :data:`MAX_LEGEND_POINTS` points: the first point (the ratio panel's
    reference) and the points of lowest and highest mean error in the last exposure.
    """
    if len(points) <= MAX_LEGEND_POINTS:
        return list(range(len(points)))
    last = df[df["exposure"] == df["exposure"].max()]
    final = [float(_pooled_point(res, last, key)["error"].mean()) for key in points]
    order = [
        j for j in np.argsort(final, kind="stable").tolist() if j != 0 and not _isnan(final[j])
    ]
    k = (MAX_LEGEND_POINTS - 1) // 2
    picked = [0] + order[:k] + order[len(order) - (MAX_LEGEND_POINTS - 1 - k) :]
    return list(dict.fromkeys(picked))


def _pooled_point(res: Results, df, key: tuple):
    for p, v in zip(res.swept, key, strict=True):
        df = df[df[p] == v] if not _isnan(v) else df[df[p].isna()]
    return df


def _title(res: Results, what: str, *, sampled: bool = True) -> str:
    """The figure's title: the scenario's name, ``what``, and the arms sampled, if any.

    ``sampled=False``: the figure says itself what it drew (the graph figures).
    """
    c = res.content
    title = f"{c['name']}: {what}" if c and "name" in c else what
    return f"{title}\n[{res.sample_note}]" if res.sample and sampled else title


class ManifestMismatch(ValueError):
    """The manifest's scenario is not the one the tables were written from (edited)."""


def _first_run_spec(res: Results):
    """The first run of the folder's scenario, re-derived from its manifest and checked.

    The manifest may have been edited: its scenario must pass the limits
    (:func:`~culture_sim.scenario.load.check_limits`). In a manifest a run wrote (one that
    records ``content_sha256``) it must also have that hash and give the first run the seed
    the tables hold; a replay must give their agents (:func:`last_exposure_traces`).

    Raises:
        ManifestMismatch: The manifest's scenario is not the tables' one.
        ScenarioError: It is invalid or beyond the limits.
    """
    from ..batch.manifest import content_sha256

    c = res.content
    if not c:
        return None
    scen = res.manifest.get("scenario") or {}
    written = scen.get("content_sha256") is not None  # by a run (not a folder made by hand)
    if written and scen["content_sha256"] != content_sha256(c):
        raise ManifestMismatch(
            "the scenario in manifest.json does not have the content_sha256 it records "
            "(the manifest was edited): the runs are not re-derived from it"
        )
    run_id = int(res.exposures["run_id"].min())
    spec = _run_spec(c, scen.get("path"), run_id)
    if spec is None:
        return None
    rows = res.exposures[res.exposures["run_id"] == run_id]
    seeds = {int(x) for x in rows["seed"].dropna()} if "seed" in rows else set()
    if written and seeds and seeds != {int(spec.seed)}:
        raise ManifestMismatch(
            f"the scenario in manifest.json gives run {run_id} the seed {spec.seed}, the "
            f"tables hold seed {sorted(seeds)[0]}: they were not written from it"
        )
    return spec


def _run_spec(content: dict, source: str | None, run_id: int | None):
    """The run ``run_id`` of the resolved scenario ``content`` (``None``: its lowest id).

    The content is validated and its limits checked before any run is derived.
    """
    from ..scenario.build import expand_runs
    from ..scenario.load import check_limits, validate_data

    sc = validate_data(content, file="manifest.json")
    check_limits(sc)
    if source:
        sc._source = str(Path(source).resolve())
    if run_id is None:
        return min(expand_runs(sc), key=lambda s: s.run_id, default=None)
    return next((s for s in expand_runs(sc) if s.run_id == run_id), None)


def _replay(spec):
    """``(run_id, model result, ticks)``: the run ``spec`` again, its ticks recorded.

    The ticks are the model's tick table as it is (columns), not the records' rows of plain
    values that ``execute_run`` would make of it.
    """
    import pandas as pd

    from ..scenario.build import build_model

    result = build_model(spec, record_ticks=True, collect=False).run()
    ticks = pd.DataFrame(result.ticks)
    ticks["run_id"] = spec.run_id
    return spec.run_id, result, ticks


def last_exposure_traces(res: Results) -> tuple[int, dict] | None:
    """The first run's last recorded exposure of each agent.

    Returns ``(run_id, {agent: (lengths, tips (k, 2), final state)})``, from ticks.csv or by
    replaying the run.
    """
    if "traces" in res._cache:
        return res._cache["traces"]
    ticks, run_id = res.ticks, int(res.exposures["run_id"].min())
    if ticks is None or ticks.empty:
        if not _replayable(res):
            return None
        spec = _first_run_spec(res)
        if spec is None:
            return None
        run_id, _, ticks = _replay(spec)
    ticks = ticks[ticks["run_id"] == run_id]
    meta = res.exposures[res.exposures["run_id"] == run_id].drop_duplicates("agent")
    if set(ticks["agent"]) != set(meta["agent"]):
        raise ManifestMismatch(
            f"run {run_id} replayed from manifest.json has other agents than the tables "
            "hold: the manifest's scenario is not the one they were written from"
        )
    lengths = {
        a: [float(x) for x in str(ln).split("|")]
        for a, ln in zip(meta["agent"], meta["lengths"], strict=True)
    }
    out = {}
    for agent, rows in ticks.groupby("agent", sort=False):
        rows = rows.sort_values("tick")
        last = rows[rows["exposure"] == rows["exposure"].max()]
        before = rows[rows["tick"] < last["tick"].min()]
        ln = lengths.get(agent)
        if ln is None:
            continue
        start = np.array([[sum(ln), 0.0]])  # outstretched: reset at the exposure's start
        if len(before) and not _resets(res.content, agent, meta):
            start = np.array([[before["tip_x"].iloc[-1], before["tip_y"].iloc[-1]]])
        pts = np.vstack([start, last[["tip_x", "tip_y"]].to_numpy(float)])
        state = [int(x) for x in str(last["state"].iloc[-1]).split("|")]
        out[agent] = (ln, pts, state)
    res._cache["traces"] = (run_id, out)
    return res._cache["traces"]


def _replayable(res: Results) -> bool:
    """Whether replaying the first run is cheap (figures must not cost a run's time).

    Not for a sampled population, nor beyond :data:`MAX_REPLAY_AGENT_TICKS` agents x ticks.
    """
    if res.sample is not None:
        return False
    ex = res.exposures
    rows = int((ex["run_id"] == ex["run_id"].min()).sum())  # agents x exposures
    per_exposure = int((res.content or {}).get("ticks_per_exposure") or 72)
    return rows * per_exposure <= MAX_REPLAY_AGENT_TICKS


def graph_records(res: Results):
    """``(rows, graph)`` of the graph figures: the first run's rows and who observes whom.

    The graph is the scenario's (rebuilt from the manifest) when the folder is small; for a
    sampled population it is the :attr:`Results.neighbourhood` with the edges of who
    attended to whom among it (rebuilding a large population would cost a run's time).
    Computed once per :class:`Results` (the graph figures share it; do not modify it).
    """
    if "graph_records" not in res._cache:
        res._cache["graph_records"] = _graph_records(res)
    return res._cache["graph_records"]


def _graph_records(res: Results):
    import networkx as nx

    df = res.exposures
    if res.sample is not None:
        rows = res.neighbourhood
        graph = nx.DiGraph()
        graph.add_nodes_from(_unique(rows["agent"]))
        links = rows[rows["model"].isin(set(rows["agent"]))]
        graph.add_edges_from(zip(links["model"], links["agent"], strict=True))
        return rows, graph
    rows = df[df["run_id"] == int(df["run_id"].min())]
    graph = None
    try:
        spec = _first_run_spec(res)
    except Exception:  # noqa: BLE001 - fall back on the attention records
        spec = None
    if spec is not None:
        from ..scenario.build import build_parts
        from ..scenario.schema import Scenario

        graph = build_parts(Scenario.model_validate(spec.scenario), spec.seed).graph
    return rows, graph


def _unique(values) -> list:
    """The distinct values in order of first appearance."""
    import pandas as pd

    return pd.unique(values).tolist()


def _resets(content: dict | None, agent: str, meta) -> bool:
    """Whether ``agent``'s last exposure starts outstretched, not where the previous ended.

    Demonstrators, synchronised imitators and the generational demonstration exposure do.
    """
    role = meta.loc[meta["agent"] == agent, "role"]
    if len(role) and role.iloc[0] == "demonstrator":
        return True
    if not content or content.get("protocol") == "generational":
        return True
    sync = (content.get("alice") or {}).get("synchronize", True)
    for entry in content.get("agents") or []:
        if entry.get("id") == agent and (entry.get("alice") or {}).get("synchronize") is not None:
            sync = entry["alice"]["synchronize"]
    pop = content.get("population") or {}
    if pop and (pop.get("alice") or {}).get("synchronize") is not None:
        sync = pop["alice"]["synchronize"]
    return bool(sync)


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
    suptitle(fig, _title(res, f"traces of the last exposure, run {run_id}"), fontsize=10)
    return fig


def _generation(meta, agent) -> float:
    g = meta.loc[meta["agent"] == agent, "generation"]
    return float(g.iloc[0]) if len(g) and not _isnan(g.iloc[0]) else 1e9


@figure("network")
def network(res: Results):
    """The observation graph of the first run, arrows in the direction of transmission.

    An arrow ``u -> v`` means v observes u; widths show how often v attended to u, colours the
    joint count; demonstrators are ringed.
    """
    import networkx as nx

    run_id = int(res.exposures["run_id"].min())
    first, graph = graph_records(res)
    if graph is None:  # who attended to whom, from the records
        graph = nx.DiGraph()
        graph.add_nodes_from(first["agent"].unique())
        graph.add_edges_from(
            (m, a)
            for a, m in zip(first["agent"], first["model"], strict=True)
            if isinstance(m, str) and m and m != "nan"
        )
    counts = first.dropna(subset=["model"]).groupby(["model", "agent"]).size()
    widths = {(u, v): float(counts.get((u, v), 0)) + 0.5 for u, v in graph.edges}
    meta = first.drop_duplicates("agent").set_index("agent")
    joints = sorted(meta["n_joints"].unique())
    jcolor = {j: agent_color(k) for k, j in enumerate(joints)}
    colors = {a: jcolor[meta.loc[a, "n_joints"]] for a in graph.nodes if a in meta.index}
    demos = [a for a in graph.nodes if a in meta.index and meta.loc[a, "role"] == "demonstrator"]
    gens = {
        a: (None if _isnan(meta.loc[a, "generation"]) else int(meta.loc[a, "generation"]))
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
    from matplotlib.lines import Line2D

    handles = [
        Line2D([], [], ls="", marker="o", color=jcolor[j], label=f"{j} joints") for j in joints
    ]
    if demos:
        handles.append(
            Line2D([], [], ls="", marker="o", mfc="none", mec="black", label="demonstrator")
        )
    ax.legend(
        handles=handles, fontsize=7, loc="upper left", bbox_to_anchor=(1.0, 1.0), frameon=False
    )
    what = f"observation graph, run {run_id} (arrow u -> v: v observes u)"
    if res.sample is not None:
        what += (
            f";\nthe {graph.number_of_nodes():,} arms nearest the demonstrators "
            f"(of {res.sample['of']:,}), arrows: who attended to whom"
        )
    ax.set_title(_title(res, what, sampled=False), fontsize=9)
    return fig
