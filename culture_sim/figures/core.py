"""The figures of a results folder: the registry, the figures' frame, and drawing them all.

Results-folder figures are registered functions. :func:`plot_results` loads the tables of a
folder once into a :class:`~culture_sim.figures.results.Results` (pandas DataFrames of
``exposures.csv``, ``runs.csv``, ``ticks.csv`` if present, plus ``manifest.json``) and calls
every registered figure; each returns a ``matplotlib.figure.Figure`` or ``None`` when it does
not apply, and is saved as ``figures/<name>.png``. Built in
(:mod:`~culture_sim.figures.builtin`): ``learning_curves``, ``traces``, ``network``.

Adding a figure from another module (studies, the paper's figures)::

    from culture_sim.figures.core import figure, new_figure

    @figure("looseness_ratio")
    def looseness_ratio(results):            # results: culture_sim.figures.Results
        if "alice.looseness" not in results.swept:
            return None                      # not applicable to this folder
        fig, ax = new_figure()
        ...                                  # draw from results.exposures (a DataFrame)
        return fig

A figure is drawn when its module has been imported. ``plot_results`` imports the modules
listed in :data:`FIGURE_MODULES` (add yours there: a one-line edit) before drawing. A figure
that raises is reported and skipped; the others are still drawn.
"""

from __future__ import annotations

import concurrent.futures as cf
import importlib
import io
import multiprocessing
import sys
import textwrap
from collections.abc import Callable, Sequence
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path

from ..batch.safe_io import subfolder, write_atomic
from .results import Results, load_results

__all__ = [
    "FIGURES",
    "FIGURE_MODULES",
    "FIGURE_DPI",
    "figure",
    "new_figure",
    "suptitle",
    "wrapped",
    "figure_title",
    "import_figure_modules",
    "plot_results",
    "save_figure",
    "png_bytes",
]

#: Registered results-folder figures, name -> function(results) -> Figure | None.
FIGURES: dict[str, Callable] = {}
#: Modules imported by :func:`plot_results` so that their ``@figure`` functions register.
FIGURE_MODULES: list[str] = [
    "culture_sim.figures.builtin",
    "culture_sim.figures.study",
    "culture_sim.figures.paper",
    "culture_sim.figures.diffusion",
]
#: Resolution of the results figures (dots per inch).
FIGURE_DPI = 120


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
    from matplotlib.figure import Figure  # matplotlib only to draw

    fig = Figure(
        figsize=(width or 3.6 * ncols + 0.6, height or 2.8 * nrows + 0.6), layout="constrained"
    )
    axes = fig.subplots(nrows, ncols, **kwargs)
    return fig, axes


def figure_title(res: Results, what: str, *, sampled: bool = True) -> str:
    """The figure's title: the scenario's name, ``what``, and the arms sampled, if any.

    ``sampled=False``: the figure says itself what it drew (the graph figures).
    """
    c = res.content
    title = f"{c['name']}: {what}" if c and "name" in c else what
    return f"{title}\n[{res.sample_note}]" if res.sample and sampled else title


def import_figure_modules() -> None:
    """Ready matplotlib (the Agg backend) and register the figures of :data:`FIGURE_MODULES`."""
    import matplotlib  # only to draw (every run imports this module)

    matplotlib.use("Agg", force=False)
    import matplotlib.backends.backend_agg  # noqa: F401 - what save_figure draws on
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
    save_figure(fig, path)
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


def save_figure(fig, path: Path) -> None:
    """Write ``fig`` as a PNG (:func:`png_bytes`) to ``path`` (:func:`_write_png`)."""
    _write_png(path, png_bytes(fig))


def png_bytes(fig) -> bytes:
    """``fig`` as a PNG at :data:`FIGURE_DPI`: the pixels ``savefig`` draws, for less.

    ``savefig`` draws a figure with a layout engine twice (once without rendering, to lay it
    out, then for real); drawn once at the file's resolution, the layout runs inside that
    draw and gives the same pixels. zlib level 1 instead of Pillow's default 6: the same
    image, written faster (a larger file).
    """
    import matplotlib.image  # matplotlib only to draw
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
