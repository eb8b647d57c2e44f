"""Solara components of the page: the arms, the observation graph, and the live plots.

Each component takes the :class:`~culture_sim.viz.view.ViewModel` (the run itself) and
re-renders when Mesa's ``update_counter`` moves (after Step, or every few ticks while
playing). A picture is redrawn only when what it shows changed: the arms every tick, the graph
and the plots when exposures close, so the whole graph of a large population costs nothing on
the ticks in between.
"""

from __future__ import annotations

import io
import math

import reacton.ipywidgets as rw
import solara
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle
from mesa.visualization.utils import update_counter

from ..figures.draw import class_color, draw_arm, draw_graph, draw_traces, draw_workspace
from .view import alice_defaults

__all__ = [
    "ArmsView",
    "GraphView",
    "ErrorView",
    "EmergenceView",
    "StatusView",
    "arms_figure",
    "graph_figure",
    "error_figure",
    "emergence_figure",
]


def _png(fig: Figure) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=fig.dpi)
    return buf.getvalue()


def _picture(make, dependencies: list, css_class: str):
    """An image of ``make()`` (a Figure), redrawn only when ``dependencies`` change."""
    value = solara.use_memo(lambda: _png(make()), dependencies)
    with solara.Column(classes=[css_class], style={"width": "100%"}) as col:
        rw.Image(value=value, format="png", layout={"width": "100%", "height": "auto"})
    return col


# --- figures (plain matplotlib, no Solara: also usable for static pictures) ---------------
def arms_figure(vm, *, panel: float = 2.3) -> Figure:
    """The sampled arms: workspace, paint traces of the last exposures, current pose.

    All arms share one Axes, each in its own cell (one Axes per arm would cost more in
    matplotlib's set-up than the drawing itself, and this picture is redrawn every tick).
    """
    k = max(1, len(vm.sample))
    ncols = math.ceil(math.sqrt(k))
    nrows = math.ceil(k / ncols)
    reach = {
        i: max(
            float(vm.pose(i)[0].sum()), max((float(sum(b[1])) for b in vm.traces[i]), default=0.0)
        )
        for i in vm.sample
    }
    cell = 2.0 * max(reach.values(), default=1.0) * 1.12
    head = 0.22 * cell  # room for the two title lines
    fig = Figure(figsize=(panel * ncols, panel * nrows * (1 + head / cell)), dpi=90)
    ax = fig.add_axes((0.005, 0.005, 0.99, 0.99))
    ax.set_axis_off()
    ax.set_xlim(0, ncols * cell)
    ax.set_ylim(-nrows * (cell + head) - 0.02 * cell, 0)
    ax.set_aspect("equal")
    for pos, i in enumerate(vm.sample):
        row, col = divmod(pos, ncols)
        x0, y0 = col * cell, -row * (cell + head) - head - cell  # the cell's lower left
        base = (x0 + cell / 2, y0 + cell / 2)
        ax.add_patch(
            Rectangle((x0 + 0.02 * cell, y0), 0.96 * cell, cell, fill=False, lw=0.6, ec="0.6")
        )
        lengths, state = vm.pose(i)
        spec = vm.specs[i]
        draw_workspace(ax, reach[i], at=base, limits=False)
        color = class_color(int(vm.classes[i])) if vm.classes[i] >= 0 else "#1f77b4"
        draw_traces(ax, [b[2] for b in vm.traces[i] if b[0] is not None], color=color, at=base)
        draw_arm(ax, lengths, state, at=base)
        last = vm.traces[i][-1][0] if vm.traces[i] else None
        where = f"exposure {last[1]}" if last is not None else "at rest"
        role = "demo" if spec.is_demonstrator else "imitator"
        ax.text(
            x0 + cell / 2,
            y0 + cell + 0.04 * cell,
            f"{spec.id} ({role}) {where}\nL={[round(x, 1) for x in lengths.tolist()]}",
            ha="center",
            va="bottom",
            fontsize=7,
        )
    return fig


def graph_figure(vm, *, size: float = 5.0) -> Figure:
    """The whole observation graph, nodes and arrows coloured by behaviour class."""
    ids = [s.id for s in vm.specs]
    colors = {a: class_color(int(vm.classes[k])) for k, a in enumerate(ids)}
    fig = Figure(figsize=(size, size), dpi=90, layout="constrained")
    ax = fig.subplots()
    draw_graph(ax, vm.graph, vm.layout, node_colors=colors, highlight=[ids[i] for i in vm.sample])
    n_cls = len(set(vm.classes[vm.classes >= 0].tolist()))
    ax.set_title(
        f"observation graph: {vm.n_agents} arms, {vm.graph.number_of_edges()} edges "
        f"(u \u2192 v: v observes u); {n_cls} behaviour classes",
        fontsize=8,
    )
    return fig


def error_figure(vm) -> Figure:
    """Mean imitation error of the imitators per exposure (per generation when generational)."""
    fig = Figure(figsize=(4.6, 3.0), dpi=90, layout="constrained")
    ax = fig.subplots()
    curves = vm.mean_error_curve()
    for g, (xs, ys) in curves.items():
        ax.plot(xs, ys, "o-", ms=3, lw=1.2, label="all imitators" if g is None else f"gen {g}")
    if len(curves) > 1 or (curves and None not in curves):
        ax.legend(fontsize=7)
    ax.set_xlabel("exposure")
    ax.set_ylabel("mean error")
    ax.set_title("imitation error per exposure", fontsize=9)
    ax.set_xlim(left=-0.5)
    ax.set_ylim(bottom=0)
    return fig


def emergence_figure(vm) -> Figure:
    """Traditions, consensus and Simpson diversity of the imitators' last behaviours."""
    fig = Figure(figsize=(4.6, 3.0), dpi=90, layout="constrained")
    ax = fig.subplots()
    pts = vm.emergence
    if pts:
        xs = [x for x, _ in pts]
        ax.step(
            xs, [m["traditions"] for _, m in pts], where="post", color="0.2", label="traditions"
        )
        top = max(m["traditions"] for _, m in pts) + 1
        ax.set_ylim(0, top * 1.3)  # headroom for the legend
        ax2 = ax.twinx()
        ax2.plot(xs, [m["consensus"] for _, m in pts], color="#2ca02c", label="consensus")
        ax2.plot(
            xs, [m["diversity_simpson"] for _, m in pts], color="#d62728", label="Simpson diversity"
        )
        ax2.set_ylim(0, 1.3)
        ax2.set_yticks([0, 0.25, 0.5, 0.75, 1])
        ax2.set_ylabel("share / index", fontsize=8)
        handles = ax.get_legend_handles_labels()[0] + ax2.get_legend_handles_labels()[0]
        ax.legend(
            handles,
            [h.get_label() for h in handles],
            fontsize=7,
            loc="upper center",
            ncol=3,
            frameon=False,
        )
    ax.set_xlabel("exposures elapsed")
    ax.set_ylabel("traditions")
    n = sum(1 for s in vm.specs if not s.is_demonstrator)
    note = f" (sample of {vm.emergence_sample})" if n > vm.emergence_sample else ""
    ax.set_title(f"emergence over imitators{note}", fontsize=9)
    return fig


# --- components ------------------------------------------------------------------------
@solara.component
def ArmsView(model):
    """The sampled arms with their fading paint traces (changes every tick)."""
    update_counter.get()
    return _picture(lambda: arms_figure(model), [model, model.tick], "culture-arms")


@solara.component
def GraphView(model):
    """The observation graph (changes when behaviour classes are recomputed)."""
    update_counter.get()
    return _picture(lambda: graph_figure(model), [model, model.measurements], "culture-graph")


@solara.component
def ErrorView(model):
    """Mean error per exposure (changes when the DataCollector collects)."""
    update_counter.get()
    return _picture(lambda: error_figure(model), [model, model.collected], "culture-error")


@solara.component
def EmergenceView(model):
    """Emergence measures over time (changes when they are recomputed)."""
    update_counter.get()
    return _picture(
        lambda: emergence_figure(model), [model, model.measurements], "culture-emergence"
    )


@solara.component
def StatusView(model):
    """Tick, exposure and population in one line."""
    update_counter.get()
    a = alice_defaults(model)
    solara.Text(
        f"tick {model.tick} / {model.total_ticks} · {model.n_agents} arms "
        f"({len(model.sample)} shown) · "
        f"{model.protocol} protocol · looseness {a.looseness:g}, proposals {a.proposals}, "
        f"synchronize {'on' if a.synchronize else 'off'} · engine {model.engine.name}",
        classes=["culture-status"],
        style={"font-size": "0.95em", "font-weight": "500"},
    )
