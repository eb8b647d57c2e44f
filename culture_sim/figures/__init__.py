"""Figures of a results folder: drawing primitives, the figure registry and the figures.

- :mod:`~culture_sim.figures.draw`: drawing primitives (arm, trace, graph) and colours;
- :mod:`~culture_sim.figures.core`: the registry of figures and
  :func:`~culture_sim.figures.core.plot_results`;
- :mod:`~culture_sim.figures.results`: loading a results folder
  (:func:`~culture_sim.figures.results.load_results`);
- :mod:`~culture_sim.figures.replay`: the first run's last traces and observation graph;
- :mod:`~culture_sim.figures.builtin`: the figures of every folder (learning curves,
  traces, network);
- :mod:`~culture_sim.figures.study`, :mod:`~culture_sim.figures.diffusion`,
  :mod:`~culture_sim.figures.paper`: the figures of the studies, of diffusion and of the paper.

The names of the first five modules are exported here. Importing the package registers the
built-in figures first, so they come first in :data:`~culture_sim.figures.core.FIGURES`.
"""

from .builtin import (
    MAX_AGENT_PANELS,
    MAX_LABEL_CHARS,
    MAX_LEGEND_POINTS,
    learning_curves,
    network,
    traces,
)
from .core import (
    FIGURE_DPI,
    FIGURE_MODULES,
    FIGURES,
    figure,
    figure_title,
    import_figure_modules,
    new_figure,
    plot_results,
    png_bytes,
    save_figure,
    suptitle,
    wrapped,
)
from .draw import (
    CLASS_COLORS,
    MAX_NAMED_NODES,
    PALETTE,
    UNCLASSED_COLOR,
    agent_color,
    class_color,
    draw_arm,
    draw_graph,
    draw_trace,
    draw_traces,
    draw_workspace,
    graph_layout,
)
from .replay import (
    MAX_REPLAY_AGENT_TICKS,
    ManifestMismatch,
    graph_records,
    last_exposure_traces,
)
from .results import (
    FIGURE_ARMS,
    FIGURE_SEED,
    MAX_NETWORK_NODES,
    Results,
    is_nan,
    load_results,
)

__all__ = [
    "CLASS_COLORS",
    "FIGURES",
    "FIGURE_ARMS",
    "FIGURE_DPI",
    "FIGURE_MODULES",
    "FIGURE_SEED",
    "MAX_AGENT_PANELS",
    "MAX_LABEL_CHARS",
    "MAX_LEGEND_POINTS",
    "MAX_NAMED_NODES",
    "MAX_NETWORK_NODES",
    "MAX_REPLAY_AGENT_TICKS",
    "ManifestMismatch",
    "PALETTE",
    "Results",
    "UNCLASSED_COLOR",
    "agent_color",
    "class_color",
    "draw_arm",
    "draw_graph",
    "draw_trace",
    "draw_traces",
    "draw_workspace",
    "figure",
    "figure_title",
    "graph_layout",
    "graph_records",
    "import_figure_modules",
    "is_nan",
    "last_exposure_traces",
    "learning_curves",
    "load_results",
    "network",
    "new_figure",
    "plot_results",
    "png_bytes",
    "save_figure",
    "suptitle",
    "traces",
    "wrapped",
]
