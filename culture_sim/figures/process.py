"""The figures of a sweep drawn by a process of its own, readied while the runs go.

Drawing a folder's figures starts with about half a second of imports (matplotlib and the
figure modules) and of matplotlib's first drawing (fonts). The runner forks a figure process
from the driver before the runs (:func:`start`): it inherits what the driver has imported
(numpy, the model...), readies the rest on another core while the runs go, then
waits (a long sweep's before the scenario's check builds the population, so that it holds
no copy of it: :func:`forks_early`). Once the tables are written, the driver hands it the
folder (:meth:`FigureProcess.draw`): it draws every figure, over several processes forked
from it when there are cores (:func:`culture_sim.figures.core.plot_results`), and answers once
every file is in place. The sweep still ends only after its figures are written, with the same files
and the same messages as drawing in the driver.

When the traces figure replays the first run (a small run), the process, once ready and
while the runs still go, replays it and draws the figures that read nothing else
(:func:`culture_sim.figures.core.draw_ahead`). They stay in memory: once the tables exist, they
are written if the folder's first run is the replayed one, row for row, else drawn again
(:meth:`culture_sim.figures.core.Ahead.figures_for`). A sweep that fails or is stopped ends the
process with them: nothing of them reaches the folder.

Only where ``fork`` exists, with two cores or more, while the driver runs no other thread (a
fork copies only the thread that forks, so a lock held by another thread would stay locked
in the child), and with half a core spare (:data:`IDLE_CORES`) or a long sweep
(:data:`LONG_SWEEP`): elsewhere the driver draws the figures itself. The process leaves stop
signals to the driver, which ends it, and it exits when its pipe to the driver closes, so it
never outlives the driver.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from pathlib import Path

from ..batch.runner import _cores, _one_line, _spare_cores

__all__ = ["FigureProcess", "start"]

#: What the driver imports before its runs, whatever they are: the scenario's check
#: (:func:`culture_sim.scenario.load.check_loaded`: the agents' specs, the behaviours) and the
#: results folder's layout (the model, hence numba and the measures). Imported before a
#: figure process is forked ahead of the check (:func:`forks_early`), so that the process
#: has them too, as a process forked after the check has: its figures use numba and the
#: measures.
DRIVER_MODULES = (
    "culture_sim.scenario.build",
    "culture_sim.rabit.behaviour",
    "culture_sim.model.model",
)

#: What the figure process imports when the traces figure will replay a run
#: (:func:`culture_sim.figures.core.last_exposure_traces`): the model, its compiled kernels loaded.
REPLAY_MODULE = "culture_sim.batch.warm"


#: Cores that must be spare (the load average's measure, the driver's own core counted free:
#: :func:`culture_sim.batch.runner._spare_cores`) for the figure process to be forked: on a
#: busy machine its imports only take turns with the runs on the same cores, and the fork's
#: shared pages copied cost more than the overlap gains.
IDLE_CORES = 0.5


#: Agent-ticks of a sweep (agents x ticks x runs) beyond which the figure process is forked
#: even on a busy machine: its imports are then a small part of what the runs take, and drawn
#: from a process forked before the runs, the figures do not pay the garbage collections of
#: the driver's large heap (the 10,000-arm W2-CLI at load 7-8: wall 24.0 s against 25.6 s).
LONG_SWEEP = 1_000_000


def _drawing_processes() -> int:
    """Processes to draw the figures over: one, and one per other spare core.

    The driver waits meanwhile: its core is counted spare.
    """
    return max(1, min(_cores(), int(_spare_cores() + 1)))


def _run_size(content: dict | None) -> tuple[int | None, int]:
    """``(agents, ticks)`` of one run of the resolved scenario (agents ``None``: unknown)."""
    content = content or {}
    if content.get("agents") is not None:
        agents = len(content["agents"])
    else:
        agents = (content.get("population") or {}).get("size")
    ticks = int(content.get("exposures") or 1) * int(content.get("ticks_per_exposure") or 72)
    return agents, ticks


def replays(content: dict | None) -> bool:
    """Whether the traces figure of a folder of this scenario replays its first run.

    The rule of :func:`culture_sim.figures.core.last_exposure_traces` (no ``ticks.csv``, a small
    run, every arm drawn), read from the resolved scenario instead of the tables; if unsure,
    yes.
    """
    try:
        from .core import MAX_REPLAY_AGENT_TICKS

        out = content.get("output") or {}
        if out.get("ticks"):
            return False
        agents, ticks = _run_size(content)
        if agents is None:
            return True
        if agents > int(out.get("figure_arms") or 1000):
            return False
        return agents * ticks <= MAX_REPLAY_AGENT_TICKS
    except Exception:  # noqa: BLE001 - a guess only: importing the model is never wrong
        return True


def _long(content: dict | None, runs: int | None) -> bool:
    """Whether the sweep has :data:`LONG_SWEEP` agent-ticks at least (unknown: no)."""
    try:
        agents, ticks = _run_size(content)
        return agents is not None and agents * ticks * int(runs or 1) >= LONG_SWEEP
    except Exception:  # noqa: BLE001 - a malformed content: no figure process then
        return False


def forks_early(content: dict | None, runs: int | None) -> bool:
    """Whether the figure process of this sweep is forked before the scenario is checked.

    For a long sweep (:data:`LONG_SWEEP`), forked whatever the load, unless the traces
    figure replays its first run (:func:`replays`: a small population, and the process
    draws that run's figures ahead from the results folder's layout, made after the
    check). The check builds the first run's population and keeps it for the run: a
    process forked after it would share those pages, then hold them as its own once the
    driver writes to them (about 1.8 GB at 10^6 arms). Any other sweep's is forked after
    the check.
    """
    return _long(content, runs) and not replays(content)


def ahead(content: dict | None) -> list[str]:
    """What the figure process imports while it waits, beside matplotlib and the figures.

    The model when the traces figure will replay a run (:func:`replays`). (The figures need
    no scipy: ``study_fidelity``'s bands are computed with numpy.)
    """
    return [REPLAY_MODULE] if replays(content) else []


class FigureProcess:
    """A started figure process, as the driver sees it: hand it a folder, or end it."""

    def __init__(self, process, conn):
        self._process = process
        self._conn = conn

    def draw(self, out: str | Path) -> str | None:
        """Draw the figures of the results folder ``out``; wait until they are written.

        Messages about single figures go to stderr from the process itself, as
        :func:`~culture_sim.figures.core.plot_results` prints them.

        Returns:
            Why the figures could not be drawn at all (as ``ExceptionType: message``), or
            ``None``.
        """
        try:
            self._conn.send(("draw", str(out), _drawing_processes()))
            error = self._conn.recv()
        except (OSError, EOFError):  # it died: a crash, the out-of-memory killer
            self._process.join()
            return (
                f"the figure process ended (exit code {self._process.exitcode}) before drawing them"
            )
        self._process.join()
        return error

    def close(self) -> None:
        """End the process if it is still there (a stop, an error, or after drawing)."""
        if self._process.is_alive():
            self._process.kill()
        self._process.join()
        with contextlib.suppress(OSError):
            self._conn.close()


def can_start(content: dict | None = None, runs: int | None = None) -> bool:
    """Whether :func:`start` would fork for this sweep now.

    Where ``fork`` exists, with two cores, no other thread in this process, and either an
    spare core (:data:`IDLE_CORES`) or a long sweep (:data:`LONG_SWEEP`).

    Args:
        content: The resolved scenario.
        runs: The number of runs of the sweep.
    """
    import multiprocessing

    return (
        _cores() >= 2
        and "fork" in multiprocessing.get_all_start_methods()
        and threading.active_count() == 1
        and (_spare_cores() >= IDLE_CORES or _long(content, runs))
    )


def start(
    content: dict | None = None, runs: int | None = None, first_run: dict | None = None
) -> FigureProcess | None:
    """Fork a figure process that readies itself now; ``None`` where :func:`can_start` is not.

    Args:
        content: The resolved scenario (what the figures will need, how long the sweep is).
        runs: The number of runs of the sweep.
        first_run: What :func:`culture_sim.figures.core.draw_ahead` needs (``layout``,
            ``scenario``, ``points``) to draw the first-run figures while the runs go, once
            the process is ready and if the driver has not asked for the figures yet
            (``None``: they are drawn with the others).
    """
    import multiprocessing

    if not can_start(content, runs):
        return None
    ctx = multiprocessing.get_context("fork")
    ours, theirs = ctx.Pipe()
    process = ctx.Process(
        target=_serve, args=(theirs, ahead(content), first_run), name="culture-sim figures"
    )
    try:
        process.start()
    except OSError:
        ours.close()
        theirs.close()
        return None
    theirs.close()
    return FigureProcess(process, ours)


def _serve(conn, modules: list[str], first_run: dict | None = None) -> None:
    """The figure process: ready the figures, then draw the folder the driver sends.

    Meanwhile, given ``first_run``, it draws the first-run figures ahead, unless the driver
    has already asked (:func:`culture_sim.figures.core.draw_ahead`): they stay in memory until the
    driver sends the folder, and die with the process if the sweep fails or is stopped.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl+C reaches the driver: its to handle
    for s in (signal.SIGTERM, getattr(signal, "SIGHUP", None)):
        if s is not None:
            signal.signal(s, signal.SIG_DFL)  # not the driver's handlers, copied by the fork
    failed = None
    try:
        from . import core as plots

        plots.import_figure_modules()
        if not conn.poll():  # still waiting: load the fonts now (asked: drawing loads them)
            plots.first_draw()
    except Exception as e:  # noqa: BLE001 - reported when the driver asks for the figures
        failed = _one_line(e)
    for module in modules if failed is None else ():
        with contextlib.suppress(Exception):
            __import__(module)
    drawn = None
    if failed is None and first_run is not None and not conn.poll():
        try:
            drawn = plots.draw_ahead(**first_run, stop=conn.poll)
        except Exception:  # noqa: BLE001 - an optimisation only: drawn from the folder then
            drawn = None
    try:
        _, out, processes = conn.recv()
    except (EOFError, OSError):  # the driver has gone, or drew nothing
        return
    if failed is None:
        try:
            plots.plot_results(out, processes=processes, ahead=drawn)
        except Exception as e:  # noqa: BLE001 - the tables stay; the driver reports it
            failed = _one_line(e)
    with contextlib.suppress(OSError):
        conn.send(failed)
