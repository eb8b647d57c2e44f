"""The paper's figures, redrawn from a results folder's CSV tables (§6-§8).

Each function takes the tables of ``culture-sim run`` (``exposures.csv``, ``ticks.csv``) as
pandas DataFrames and returns a ``matplotlib.figure.Figure`` laid out as in the paper:

- :func:`behaviour_figure`: Fig. 4, the traces of the model behaviours;
- :func:`comparison_figure`: Figs. 5-7, two conditions' learning curves (mean as a thick
  line, standard deviation bars, each run dotted) above the ratio of their means;
- :func:`development_grid`: Figs. 8-9, the imitator's trace after each exposure with the
  three previous ones fading;
- :func:`population_figure`: Figs. 10-16, the trace of every arm of a chain or a ring, with
  the arrows of transmission (model -> imitator).

The arm and trace drawings are the shared primitives of :mod:`culture_sim.figures.draw` (the same
pictures as ``culture-sim plot``).

Typical use::

    tables = read_tables("reports/paper/s7_1_loose_matching")
    fig = comparison_figure(tables["exposures"], "loose", "exact")
    fig.savefig("fig5.png", dpi=150)
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from pathlib import Path

import networkx as nx
import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from matplotlib.patches import FancyArrowPatch

from ..rabit.arm import forward_kinematics
from .core import figure
from .draw import draw_arm, draw_traces, draw_workspace

__all__ = [
    "read_tables",
    "parse_vector",
    "parse_vectors",
    "exposure_trace",
    "agent_lengths",
    "condition_matrix",
    "behaviour_figure",
    "comparison_figure",
    "development_grid",
    "population_figure",
    "points_figure",
    "observation_graph",
    "paper_figure",
]


# --- reading the tables ----------------------------------------------------------------------
def read_tables(folder: str | Path) -> dict[str, pd.DataFrame]:
    """``exposures``, ``runs`` and (when written) ``ticks`` of a results folder."""
    folder = Path(folder)
    out = {}
    for name in ("exposures", "runs", "ticks"):
        path = folder / f"{name}.csv"
        if path.exists():
            out[name] = pd.read_csv(path, dtype={"lengths": str, "action": str, "state": str})
    return out


def parse_vector(text: str) -> np.ndarray:
    """``"10|0|-10"`` (the CSV form of actions, states and lengths) as a numpy array."""
    return np.array([float(x) for x in str(text).split("|")])


def parse_vectors(texts: Sequence[str]) -> np.ndarray:
    """Many texts of :func:`parse_vector`, all of one length ``k``, as an ``(n, k)`` array.

    Each distinct text is parsed once (a column of actions or states repeats few of them).

    Raises:
        ValueError: The texts hold vectors of different lengths.
    """
    texts = texts.tolist() if hasattr(texts, "tolist") else list(texts)
    if not texts:
        return np.zeros((0, 0))
    index = {t: k for k, t in enumerate(dict.fromkeys(texts))}
    rows = [parse_vector(t) for t in index]
    if len({len(r) for r in rows}) > 1:
        raise ValueError(f"vectors of different lengths: {sorted({len(r) for r in rows})}")
    which = np.fromiter(map(index.__getitem__, texts), dtype=np.intp, count=len(texts))
    return np.array(rows)[which]


def agent_lengths(
    exposures: pd.DataFrame, run_id: int, agent: str, exposure: int | None = None
) -> np.ndarray:
    """The agent's segment lengths in one exposure (default its last recorded one)."""
    rows = exposures[(exposures.run_id == run_id) & (exposures.agent == agent)]
    if exposure is None:
        row = rows.loc[rows.exposure.idxmax()]
    else:
        row = rows[rows.exposure == exposure].iloc[0]
    return parse_vector(row["lengths"])


def exposure_trace(
    ticks: pd.DataFrame, run_id: int, agent: str, exposure: int, lengths: Sequence[float]
) -> np.ndarray:
    """The tip positions of one exposure, its starting point included: ``(k + 1, 2)``.

    The starting point is the tip before the exposure's first action, recovered from that
    tick's state and action (``state - action``), so it is right with or without
    synchronisation.
    """
    rows = ticks[
        (ticks.run_id == run_id) & (ticks.agent == agent) & (ticks.exposure == exposure)
    ].sort_values("tick")
    if rows.empty:
        return np.zeros((0, 2))
    first = rows.iloc[0]
    before = (parse_vector(first["state"]) - parse_vector(first["action"])) % 360
    start = forward_kinematics(lengths, before)[-1]
    return np.vstack([start, rows[["tip_x", "tip_y"]].to_numpy(dtype=float)])


def condition_matrix(exposures: pd.DataFrame, agent: str, column: str = "error") -> np.ndarray:
    """``(runs, exposures)`` matrix of one agent's per-exposure ``column``, runs in order."""
    rows = exposures[exposures.agent == agent]
    table = rows.pivot_table(index="run_id", columns="exposure", values=column, aggfunc="first")
    return table.sort_index().sort_index(axis=1).to_numpy(dtype=float)


def observation_graph(exposures: pd.DataFrame, run_id: int | None = None) -> nx.DiGraph:
    """The graph of who observed whom (``model -> agent``) in one run.

    Nodes are ordered by generation (demonstrators first, then along the chain), then by
    name with numbers compared as numbers (``imitator2`` before ``imitator10``), so a chain
    reads left to right and a ring goes round in agent order.
    """
    run = int(exposures.run_id.min()) if run_id is None else run_id
    rows = exposures[exposures.run_id == run]
    gen = rows.groupby("agent").generation.min()

    def order(agent: str):
        g = gen.get(agent)
        parts = re.split(r"(\d+)", str(agent))
        return (
            0 if pd.notna(g) else 1,
            float(g) if pd.notna(g) else 0.0,
            [int(p) if p.isdigit() else p for p in parts],
        )

    g = nx.DiGraph()
    g.add_nodes_from(sorted(dict.fromkeys(rows.agent), key=order))
    for model, agent in rows[["model", "agent"]].dropna().drop_duplicates().itertuples(index=False):
        g.add_edge(str(model), str(agent))
    return g


# --- Fig. 4 ----------------------------------------------------------------------------------
def behaviour_figure(
    ticks: pd.DataFrame, exposures: pd.DataFrame, titles: dict[str, str] | None = None
) -> Figure:
    """Fig. 4: one panel per demonstrator, the trace of its behaviour (exposure 0, run 0)."""
    run = int(ticks.run_id.min())
    agents = list(dict.fromkeys(exposures[exposures.run_id == run].agent))
    fig = Figure(figsize=(2.2 * len(agents), 2.4), layout="constrained")
    axes = np.atleast_1d(fig.subplots(1, len(agents)))
    for ax, agent in zip(axes, agents, strict=True):
        lengths = agent_lengths(exposures, run, agent, 0)
        draw_workspace(ax, float(np.sum(lengths)))
        draw_traces(ax, [exposure_trace(ticks, run, agent, 0, lengths)], color="C0")
        draw_arm(ax, lengths, np.zeros(len(lengths)), linewidth=1.5, joint_size=8)
        ax.set_title((titles or {}).get(agent, f"({agent})"), fontsize=9)
    return fig


# --- Figs. 5-7 -------------------------------------------------------------------------------
def comparison_figure(
    exposures: pd.DataFrame,
    agent_a: str,
    agent_b: str,
    *,
    label_a: str | None = None,
    label_b: str | None = None,
    column: str = "error",
    title: str | None = None,
) -> Figure:
    """Figs. 5-7: condition A (top), condition B (middle), ratio of the means A / B (bottom).

    Each condition panel shows every run dotted, the mean over runs as a thick line and the
    standard deviation as vertical bars; exposures are numbered from 1 as in the paper.
    """
    a, b = (
        condition_matrix(exposures, agent_a, column),
        condition_matrix(exposures, agent_b, column),
    )
    x = np.arange(1, a.shape[1] + 1)
    fig = Figure(figsize=(4.6, 6.2), layout="constrained")
    axes = fig.subplots(3, 1, sharex=True)
    top = max(np.nanmax(a), np.nanmax(b)) * 1.05
    _condition_panel(axes[0], x, a, label_a or agent_a, "C0", top)
    _condition_panel(axes[1], x, b, label_b or agent_b, "C3", top)
    ratio = np.nanmean(a, axis=0) / np.nanmean(b, axis=0)
    axes[2].plot(x, ratio, "o-", color="k", lw=1.6, ms=3)
    axes[2].axhline(1.0, color="0.6", lw=0.8, ls="--")
    axes[2].set_ylabel("ratio of means")
    axes[2].set_title(f"{label_a or agent_a} / {label_b or agent_b}", fontsize=9)
    axes[2].set_xlabel("exposure")
    axes[2].set_xticks(x)
    axes[2].set_ylim(0, max(1.2, float(np.nanmax(ratio)) * 1.1))
    if title:
        fig.suptitle(title, fontsize=10)
    return fig


def _condition_panel(ax, x: np.ndarray, m: np.ndarray, label: str, color: str, top: float) -> None:
    """One condition of Figs. 5-7: its runs ``m`` dotted, their mean and standard deviation."""
    for run in m:
        ax.plot(x, run, ":", color=color, lw=0.8, alpha=0.7)
    ax.errorbar(
        x,
        np.nanmean(m, axis=0),
        yerr=np.nanstd(m, axis=0),
        color=color,
        lw=2.4,
        capsize=3,
        elinewidth=1,
    )
    ax.set_ylim(0, top)
    ax.set_ylabel(r"$\mu_{error}$")
    ax.set_title(f"{label} ({m.shape[0]} runs)", fontsize=9)


# --- Figs. 8-9 -------------------------------------------------------------------------------
def development_grid(
    ticks: pd.DataFrame,
    exposures: pd.DataFrame,
    agent: str,
    *,
    run_id: int | None = None,
    exposures_shown: Sequence[int] | None = None,
    history: int = 3,
    ncols: int = 5,
    title: str | None = None,
) -> Figure:
    """Figs. 8-9: after each exposure, the imitator's trace with the ``history`` previous ones.

    Panels go left to right, top to bottom; each shows the current exposure's trace in full
    and the previous ones fading, the arm drawn outstretched at its current lengths, and the
    lengths in the title (the embodiment changes between panels).
    """
    run = int(ticks.run_id.min()) if run_id is None else run_id
    rows = exposures[(exposures.run_id == run) & (exposures.agent == agent)]
    shown = list(exposures_shown) if exposures_shown is not None else sorted(rows.exposure)
    reach = max(float(np.sum(parse_vector(v))) for v in rows.lengths)
    nrows = int(np.ceil(len(shown) / ncols))
    fig = Figure(figsize=(1.5 * ncols, 1.6 * nrows + 0.3), layout="constrained")
    axes = np.atleast_2d(fig.subplots(nrows, ncols)).ravel()
    cache: dict[int, np.ndarray] = {}
    own = ticks[(ticks.run_id == run) & (ticks.agent == agent)]  # filtered once, not per panel
    recorded = set(rows.exposure)

    def trace(e: int) -> np.ndarray:
        if e not in cache:
            cache[e] = exposure_trace(own, run, agent, e, agent_lengths(rows, run, agent, e))
        return cache[e]

    for ax, e in zip(axes, shown, strict=False):
        draw_workspace(ax, reach)
        past = [k for k in range(e - history, e + 1) if k in recorded]
        draw_traces(ax, [trace(k) for k in past], color="C0")
        lengths = agent_lengths(rows, run, agent, e)
        ax.set_title(f"{e + 1}: [{'|'.join(f'{v:g}' for v in lengths)}]", fontsize=7)
    for ax in axes[len(shown) :]:
        ax.set_axis_off()
    if title:
        fig.suptitle(title, fontsize=9)
    return fig


# --- Figs. 10-16 -----------------------------------------------------------------------------
def population_figure(
    ticks: pd.DataFrame,
    exposures: pd.DataFrame,
    graph: nx.DiGraph,
    *,
    run_id: int | None = None,
    layout: str = "chain",
    exposure: dict | int | None = None,
    title: str | None = None,
) -> Figure:
    """Figs. 10-16: each arm's trace in one exposure, with arrows model -> imitator.

    Args:
        ticks: The ``ticks.csv`` table.
        exposures: The ``exposures.csv`` table.
        graph: The observation graph (``u -> v``: v observes u) over the agent ids.
        run_id: Which run (default the first).
        layout: ``chain`` (arms left to right in graph order) or ``ring`` (arms on a circle,
            arrows between neighbours, as in Figs. 15-16).
        exposure: The exposure drawn, one for all or ``{agent: exposure}``; default each
            agent's last recorded exposure (a chain's demonstration exposure).
        title: Figure title.
    """
    run = int(ticks.run_id.min()) if run_id is None else run_id
    rows = exposures[exposures.run_id == run]
    fig, centres, (w, h) = _population_layout(list(graph.nodes), layout)
    last = rows.groupby("agent").exposure.max()
    run_ticks = ticks[ticks.run_id == run]  # filtered once, not per arm
    for a in graph.nodes:
        e = exposure.get(a) if isinstance(exposure, dict) else exposure
        e = int(last[a]) if e is None else int(e)
        lengths = agent_lengths(rows, run, a, e)
        cx, cy = centres[a]
        ax = fig.add_axes((cx - w / 2, cy - h / 2, w, h))
        own = run_ticks[run_ticks.agent == a]
        tr = exposure_trace(own, run, a, e, lengths)
        draw_workspace(ax, float(np.sum(lengths)))
        draw_traces(ax, [tr], color="C0")
        if len(tr):
            end = own[own.exposure == e]
            state = parse_vector(end.sort_values("tick").iloc[-1]["state"])
            draw_arm(ax, lengths, state, linewidth=1.2, joint_size=5)
        ax.set_title(f"{a} [{'|'.join(f'{v:g}' for v in lengths)}]", fontsize=7, pad=2)
    for u, v in graph.edges:
        _box_arrow(fig, centres[u], centres[v], w, h)
    if title:
        fig.suptitle(title, fontsize=9)
    return fig


def _population_layout(agents: list, layout: str) -> tuple[Figure, dict, tuple[float, float]]:
    """``(figure, {agent: box centre}, (box width, height))`` in figure fractions.

    ``ring``: clockwise from the top, so that each arm's model (the previous one) is the arm
    counter-clockwise from it, as in the paper; ``chain``: left to right.
    """
    n = len(agents)
    if layout == "ring":
        size = 7.0 if n > 3 else 5.4
        w = h = 0.25 if n > 3 else 0.34
        angles = np.pi / 2 - 2 * np.pi * np.arange(n) / n
        radius = 0.5 - w / 2 - 0.06
        centres = {
            a: np.array([0.5 + radius * np.cos(t), 0.47 + radius * np.sin(t)])
            for a, t in zip(agents, angles, strict=True)
        }
        return Figure(figsize=(size, size)), centres, (w, h)
    centres = {a: np.array([(k + 0.5) / n, 0.45]) for k, a in enumerate(agents)}
    return Figure(figsize=(2.4 * n, 2.8)), centres, (0.8 / n, 0.8 * 2.4 * n / 2.8 / n)


def _box_arrow(fig: Figure, p: np.ndarray, q: np.ndarray, w: float, h: float) -> None:
    """An arrow from the box centred at ``p`` to the one at ``q`` (boxes ``w`` x ``h``)."""
    d = q - p
    k = 0.5 / max(abs(d[0]) / w, abs(d[1]) / h)  # leave each box along the line between centres
    start, stop = p + d * (k + 0.01), q - d * (k + 0.01)
    fig.add_artist(
        FancyArrowPatch(
            tuple(start),
            tuple(stop),
            transform=fig.transFigure,
            arrowstyle="-|>",
            mutation_scale=14,
            color="0.25",
            lw=1.4,
        )
    )


# --- culture-sim plot: the paper figure of a paper results folder -----------------------------
#: Scenario name prefix -> (agent A, agent B, label A, label B) of the §7.1-7.3 comparisons.
COMPARISONS = {
    "paper-7.1": ("loose", "exact", "loose", "exact"),
    "paper-7.2": ("sync", "nosync", "sync", "no sync"),
    "paper-7.3": ("proprio", "noproprio", "proprioception", "none"),
}


@figure("paper")
def paper_figure(results) -> Figure | None:
    """The paper's figure for a folder of ``scenarios/paper/`` (``figures/paper.png``)."""
    name = str((results.content or {}).get("name", ""))
    ex, ticks = results.exposures, results.ticks
    if not name.startswith("paper-"):
        return None
    for prefix, (a, b, la, lb) in COMPARISONS.items():
        if name.startswith(prefix):
            return comparison_figure(ex, a, b, label_a=la, label_b=lb, title=name)
    if ticks is None:
        return None
    if name.startswith("paper-fig4"):
        return behaviour_figure(ticks, ex)
    if name.startswith("paper-7.4"):
        return development_grid(ticks, ex, "imitator0", ncols=7, title=name)
    if name.startswith("paper-8."):
        layout = "ring" if name.startswith("paper-8.2") else "chain"
        return population_figure(ticks, ex, observation_graph(ex), layout=layout, title=name)
    return None


def points_figure(
    last: pd.DataFrame,
    agents: Sequence[str],
    column: str,
    *,
    label: str,
    title: str,
    line: float | None = None,
) -> Figure:
    """One measure of each agent by sweep point: every run as a dot, the mean as a bar.

    ``last``: one row per run and agent with a ``point`` column
    (:func:`culture_sim.figures.study.imitator_exposures`); ``line``: a reference level.
    """
    points = list(dict.fromkeys(last["point"]))
    fig = Figure(figsize=(1.1 * len(points) + 1.6, 3.0), layout="constrained")
    ax = fig.subplots()
    width = 0.7 / max(1, len(agents))
    for a, agent in enumerate(agents):
        x0 = (a - (len(agents) - 1) / 2) * width
        for k, p in enumerate(points):
            y = last[(last["point"] == p) & (last["agent"] == agent)][column].to_numpy(float)
            ax.scatter(np.full(len(y), k + x0), y, s=12, color=f"C{a}", alpha=0.7,
                       label=agent if k == 0 else None)  # fmt: skip
            ax.hlines(np.nanmean(y), k + x0 - width / 2, k + x0 + width / 2, color=f"C{a}", lw=2)
    if line is not None:
        ax.axhline(line, color="0.6", lw=0.8, ls=":")
    ax.set_xticks(range(len(points)), points, fontsize=8)
    ax.set_ylabel(label)
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=8, frameon=False)
    return fig
