"""Figures keep their text on the canvas; graphs of up to ~100 nodes carry the nodes' names.

Measured with the renderer: every drawn text's window extent (titles, labels, legends, tick
labels, node names) must lie inside the figure, at the resolution the files are written.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import networkx as nx
import pytest
import yaml
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.text import Annotation, Text

from culture_sim import figures as plots
from culture_sim import run_scenario

ROOT = Path(__file__).resolve().parents[1]


def drawn_texts(fig) -> list[tuple[str, object]]:
    """``(text, window extent)`` of every text the figure draws, at the files' resolution.

    Tick labels count through their axis (only the ticks inside the view are drawn); a node
    name is drawn when its node is inside the axes.
    """
    fig.set_dpi(plots.FIGURE_DPI)
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    renderer = canvas.get_renderer()
    tick_labels, out = set(), []
    for ax in fig.axes:
        for axis in (ax.xaxis, ax.yaxis):
            for tick in axis.get_major_ticks() + axis.get_minor_ticks():
                tick_labels |= {id(tick.label1), id(tick.label2)}
            box = axis.get_tightbbox(renderer) if axis.get_visible() else None
            if box is not None:
                out.append((f"{axis.axis_name} axis", box))
    for text in fig.findobj(Text):
        if id(text) in tick_labels or not text.get_visible() or not text.get_text().strip():
            continue
        if isinstance(text, Annotation) and text.axes is not None:
            x, y = text.axes.transData.transform(text.xy)
            if not text.axes.bbox.contains(x, y):
                continue
        out.append((text.get_text(), text.get_window_extent(renderer)))
    return out


def outside(fig) -> list[str]:
    texts = drawn_texts(fig)
    width, height = fig.bbox.width, fig.bbox.height
    return [
        f"{text[:50]!r} at {[round(v) for v in box.extents]} (canvas {width:.0f}x{height:.0f})"
        for text, box in texts
        if box.x0 < -0.5 or box.y0 < -0.5 or box.x1 > width + 0.5 or box.y1 > height + 0.5
    ]


def run(tmp: Path, scenario: dict, name: str) -> plots.Results:
    path = tmp / f"{name}.yaml"
    path.write_text(yaml.safe_dump(scenario, sort_keys=False))
    out = tmp / name
    run_scenario(str(path), out, workers=1, progress=False, plots=False)
    return plots.load_results(out)


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    """scenarios/sweep.yaml, reduced: its learning curves had their title cut."""
    scenario = yaml.safe_load((ROOT / "scenarios" / "sweep.yaml").read_text())
    scenario.update(replicates=2, exposures=3, engine="reference")
    return run(tmp_path_factory.mktemp("sweep"), scenario, "sweep")


@pytest.fixture(scope="module")
def named_graph(tmp_path_factory):
    """A diffusion over the 77 named characters of Les Miserables (networkx's graph)."""
    tmp = tmp_path_factory.mktemp("lesmis")
    nx.write_graphml(nx.les_miserables_graph(), tmp / "lesmis.graphml")
    scenario = {
        "name": "les-miserables",
        "seed": 2,
        "replicates": 1,
        "exposures": 2,
        "engine": "reference",
        "population": {
            "embodiments": [{"lengths": [20, 20, 20], "share": 1}],
            "demonstrators": [{"node": "Valjean", "behaviour": "paper.c"}],
        },
        "graph": {"kind": "file", "path": "lesmis.graphml"},
        "alice": {"metric": {"action": 1, "state": 0, "effect": 0}},
    }
    return run(tmp, scenario, "lesmis")


def figures_of(res: plots.Results):
    plots.import_figure_modules()
    for name, draw in plots.FIGURES.items():
        fig = draw(res)
        if fig is not None:
            yield name, fig


@pytest.mark.parametrize("folder", ["sweep", "named_graph"])
@pytest.mark.xdist_group("figure_text")
def test_no_text_leaves_the_canvas(folder, request):
    res = request.getfixturevalue(folder)
    drawn = 0
    for name, fig in figures_of(res):
        assert not outside(fig), (name, outside(fig))
        drawn += 1
    assert drawn >= 4


@pytest.mark.xdist_group("figure_text")
def test_learning_curves_title_is_whole(sweep):
    fig = plots.learning_curves(sweep)
    title = fig.get_suptitle()
    whole = "sweep-looseness: learning curves (mean ± std over replicates)"
    assert " ".join(title.split()) == whole  # wrapped to the figure's width, not cut
    assert not outside(fig)


@pytest.mark.parametrize(("name", "drawings"), [("network", 1), ("diffusion_graph", 2)])
@pytest.mark.xdist_group("figure_text")
def test_graph_figures_name_every_node_and_keep_the_legend_clear(named_graph, name, drawings):
    plots.import_figure_modules()  # the registry holds every figure module's figures
    fig = plots.FIGURES[name](named_graph)
    nodes = set(nx.les_miserables_graph())
    texts = drawn_texts(fig)
    graph_axes = [ax for ax in fig.axes if any(isinstance(t, Annotation) for t in ax.texts)]
    assert len(graph_axes) == drawings
    for ax in graph_axes:
        names = {a.get_text() for a in ax.texts if isinstance(a, Annotation)}
        assert names == nodes
    legends = [ax.get_legend() for ax in fig.axes if ax.get_legend() is not None]
    assert legends
    renderer = fig.canvas.get_renderer()
    for legend in legends:
        box = legend.get_window_extent(renderer)
        for ax in graph_axes:  # outside every drawing of the graph
            assert not box.overlaps(ax.get_window_extent(renderer)), name
    assert all(text for text, _ in texts)


@pytest.mark.xdist_group("figure_text")
def test_diffusion_figures_of_a_parquet_folder(sweep, tmp_path):
    from culture_sim.batch.frames import write_parquet

    folder = tmp_path / "parquet"
    shutil.copytree(sweep.out_dir, folder)
    write_parquet(folder, [p.stem for p in folder.glob("*.csv")])
    assert not list(folder.glob("*.csv"))
    res = plots.load_results(folder)
    plots.import_figure_modules()
    for name in ("diffusion_curves", "learning_curves"):
        fig = plots.FIGURES[name](res)
        assert fig is not None and not outside(fig), name
