"""What ``culture-sim run`` does: every run of a scenario into a results folder, then its figures.

Typical use::

    from culture_sim import run_scenario
    summary = run_scenario("scenarios/chain.yaml", "reports/chain")
    print(summary.table()); raise SystemExit(summary.exit_code)

The runs and the tables are the batch layer's (:func:`culture_sim.batch.run_scenario`,
whose keyword arguments this takes too); the figures are drawn here, in this process, once
the tables are written (:func:`culture_sim.figures.core.plot_results`).
"""

from __future__ import annotations

import concurrent.futures as cf
import sys
from pathlib import Path

from .batch import runner
from .batch.errors import one_line
from .batch.executors import cores
from .batch.progress import BatchSummary
from .figures.core import plot_results

__all__ = ["run_scenario", "draw_figures"]

#: Figures drawn in parallel (forked processes) from a folder of at least this many runs.
PARALLEL_FIGURES_RUNS = 1000


def run_scenario(
    scenario,
    out_dir=None,
    executor: cf.Executor | None = None,
    *,
    plots: bool = True,
    **options,
) -> BatchSummary:
    """Run every replicate of every sweep point, write the results folder, draw its figures.

    Args:
        scenario: A scenario file, a loaded scenario (``load_scenario``) or a
            :class:`~culture_sim.batch.Sweep`.
        out_dir: The results folder (default ``reports/<scenario name>``).
        executor: Any ``concurrent.futures.Executor`` (default: a process pool over all
            cores, or this process for one run or ``workers=1``).
        plots: Draw the figures (``figures/*.png``) once the tables are written.
        **options: The batch runner's options (``workers``, ``scheduler``, ``resume``,
            ``progress``, ``overrides``, ...: see
            :func:`culture_sim.batch.run_scenario`).

    Returns:
        The sweep's :class:`~culture_sim.batch.BatchSummary`; ``plot_error`` says why
        the figures could not be drawn, if they could not (the tables are kept).
    """
    summary = runner.run_scenario(scenario, out_dir, executor, **options)
    if plots:
        processes = cores() if (summary.total or 0) >= PARALLEL_FIGURES_RUNS else 1
        summary.plot_error = draw_figures(summary.out_dir, processes=processes)
        if (summary.out_dir / "figures").is_dir():
            summary.files["figures"] = summary.out_dir / "figures"
    return summary


def draw_figures(out: Path, *, processes: int = 1) -> str | None:
    """Draw the figures of the folder ``out``; return why they could not be, if they could not.

    A figure that fails is reported on stderr and the others are drawn
    (:func:`~culture_sim.figures.core.plot_results`); an error that stops them all is
    returned and printed, and the tables stay as they are.
    """
    try:
        plot_results(out, processes=processes)
    except Exception as exc:  # noqa: BLE001 - the tables stay; the failure is reported
        msg = one_line(exc)
        print(f"culture-sim: the figures of {out} could not be drawn: {msg}", file=sys.stderr)
        return msg
    return None
