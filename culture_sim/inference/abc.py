"""ABC-SMC: which settings of a scenario explain observed statistics (``culture-sim infer``).

The sampler is pyabc's (the ``[inference]`` extra): sequential Monte Carlo over populations of
``particles`` accepted parameter vectors, each generation accepting those whose simulated
statistics come closer to the observed ones than a shrinking epsilon (the median distance of
the previous generation), with perturbation kernels fitted to the previous population and
the run's history in a SQLite database, from which a stopped inference resumes.

A particle is a point of the scenario, ``{path: value}`` over the ``inference.parameters``;
its statistics are the means over ``replicates`` runs of that point
(:mod:`culture_sim.inference.statistics`). Runs go to the same executors as a sweep's: a local
process pool (every core by default, one process with ``workers=1``) or a Dask cluster.

Typical use::

    from culture_sim.inference.abc import infer
    result = infer("scenarios/studies/inference_conformity.yaml", "reports/fit")
    print(result.summary)        # posterior mean, median, 95 % interval per parameter
"""

from __future__ import annotations

import contextlib
import copy
import json
import logging
import math
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..batch.cluster import connect_dask
from ..batch.errors import ResultsFolderError
from ..batch.executors import cores, process_pool
from ..batch.folder import check_empty, resolve_results_folder
from ..batch.lock import FolderLock
from ..batch.manifest import content_sha256, now, read_manifest, write_manifest
from ..batch.signals import stop_on_signals
from ..scenario.build import execute_run
from ..scenario.design import checked_parameter
from ..scenario.errors import ScenarioError
from ..scenario.load import load_scenario
from ..scenario.paths import parse_path, set_path
from ..scenario.runs import RunSpec, derive_seed, resolve_point
from .report import posterior_summary, write_outputs
from .statistics import Statistics, check_statistics, read_observed

__all__ = [
    "Inference",
    "InferenceResult",
    "ParticleModel",
    "plan_inference",
    "infer",
    "DATABASE",
    "INSTALL_INFERENCE",
]

#: The sampler's database in the results folder.
DATABASE = "abc.db"
#: The sampler's record of the distance's scale weights (read back on resume).
SCALES = "scales.json"
INSTALL_INFERENCE = "pip install 'culture-sim[inference]'"
#: Keys of ``inference:`` a resume may change (how far the inference goes).
_STOPPING = ("populations", "final_epsilon", "max_runs")


def _pyabc():
    """pyabc, with its INFO logging (a line per step) turned down to warnings."""
    try:
        import pyabc  # the [inference] extra
    except ImportError:
        raise ScenarioError(
            "inference", f"pyabc for culture-sim infer, which is not installed: {INSTALL_INFERENCE}"
        ) from None
    for name in ("ABC", "pyabc", "Epsilon", "Distance", "Acceptor", "Sampler", "History"):
        logging.getLogger(name).setLevel(logging.WARNING)
    return pyabc


# --- the plan ---------------------------------------------------------------------------------
@dataclass
class Inference:
    """A checked inference: what to vary, what to compare, and the observed values.

    Attributes:
        scenario: The loaded scenario.
        block: Its ``inference:`` block.
        priors: Dotted path -> :class:`~culture_sim.scenario.schema.Prior`, in order.
        statistics: How a run's statistics are computed.
        observed: The observed statistics (``{id: value}``).
        observed_runs: How many observed runs (rows) they are the means of.
        content: The scenario's resolved content for one run (``sweep`` and ``inference``
            left out, graph files made absolute): each particle sets its values in a copy.
    """

    scenario: object
    block: object
    priors: dict
    statistics: Statistics
    observed: dict[str, float]
    observed_runs: int = 1
    content: dict = field(default_factory=dict)


def plan_inference(scenario) -> Inference:
    """Check a scenario's ``inference:`` block against the scenario and its observed data.

    Args:
        scenario: A loaded scenario (:func:`~culture_sim.scenario.load_scenario`).

    Raises:
        ScenarioError: No ``inference:`` block; a sweep or design beside it; an unknown
            parameter path, a prior outside the key's domain or on an integer key; a
            statistic that is not a measure, or not a column of the observed data; observed
            data with empty (NaN) values. The error names the field.
    """
    block = scenario.inference
    file = getattr(scenario, "_file", None)
    try:
        if block is None:
            raise ScenarioError(
                "inference", "an inference: block (observed, parameters, statistics)", "none"
            )
        for key in ("sweep", "design"):
            if getattr(scenario, key):
                raise ScenarioError(
                    key, f"no {key} in a scenario to infer (the inference draws its own points)"
                )
        for path, prior in block.parameters.items():
            param = checked_parameter(scenario, path, prior, ("inference", "parameters"))
            if param.integer:
                raise ScenarioError(
                    f'inference.parameters["{path}"]',
                    "a key that takes any number (this one takes integers; priors are continuous)",
                )
        check_statistics(block.statistics)
        base = Path(scenario.source).parent if scenario.source else Path.cwd()
        observed, n_observed = read_observed(block, scenario.exposures, base)
    except ScenarioError as e:
        raise e.with_file(file) if file else e from None
    content = resolve_point(scenario, {}).model_dump(mode="json")
    content.pop("inference", None)
    return Inference(
        scenario=scenario,
        block=block,
        priors=dict(block.parameters),
        statistics=Statistics(block.statistics, scenario.exposures),
        observed=observed,
        observed_runs=n_observed,
        content=content,
    )


def prior_distribution(priors: dict):
    """The pyabc ``Distribution`` of the priors (scipy.stats distributions by name)."""
    pyabc = _pyabc()
    rvs = {}
    for path, p in priors.items():
        if p.prior == "uniform":
            rvs[path] = pyabc.RV("uniform", p.low, p.high - p.low)
        elif p.prior == "loguniform":
            rvs[path] = pyabc.RV("loguniform", p.low, p.high)
        else:  # normal, truncated to [low, high]
            a, b = (p.low - p.mean) / p.sd, (p.high - p.mean) / p.sd
            rvs[path] = pyabc.RV("truncnorm", a, b, loc=p.mean, scale=p.sd)
    return pyabc.Distribution(**rvs)


# --- the model of one particle ------------------------------------------------------------------
class ParticleModel:
    """A particle's statistics: ``replicates`` runs of the scenario at its point, averaged.

    Picklable (plain data), called where the sampler puts it. Each call draws its runs' seeds
    from numpy's global generator, which pyabc seeds (from the master seed in one process,
    afresh in each parallel job), so that every evaluation is an independent draw.

    Args:
        content: The scenario's resolved content for one run.
        statistics: How a run's statistics are computed.
        replicates: Runs per particle.
    """

    def __init__(self, content: dict, statistics: Statistics, replicates: int):
        self.content = content
        self.statistics = statistics
        self.replicates = int(replicates)

    def runs(self, parameters: dict, seed: int) -> list[dict]:
        """The ``{"run", "diffusion"}`` records of the particle's runs."""
        content = copy.deepcopy(self.content)
        point = {}
        for path, value in parameters.items():
            point[path] = float(value)
            set_path(content, parse_path(path), float(value))
        out = []
        for r in range(self.replicates):
            spec = RunSpec(0, r, derive_seed(seed, point, r), point, content)
            records = execute_run(spec)
            out.append({"run": records.run, "diffusion": records.tables.get("diffusion", [])})
        return out

    def __call__(self, parameters) -> dict[str, float]:
        """The statistics of the particle ``parameters`` (``{path: value}``)."""
        seed = int(np.random.randint(0, 2**62))
        return self.statistics.of_runs(self.runs(dict(parameters), seed))


def distance_function(kind: str, scale_file: Path, initial: dict | None = None):
    """The pyabc distance of ``distance:``.

    ``standardised``: euclidean after dividing each statistic by its sd over the calibration
    sample from the prior (fitted once; ``initial`` gives the weights back on resume);
    ``adaptive``: the same refitted at every generation (Prangle 2017); ``euclidean``: no
    scaling.
    """
    pyabc = _pyabc()
    from pyabc.distance import standard_deviation  # the [inference] extra

    if kind == "euclidean":
        return pyabc.PNormDistance(p=2)
    return pyabc.AdaptivePNormDistance(
        p=2,
        scale_function=standard_deviation,
        fit_scale_ixs={0} if kind == "standardised" else np.inf,
        initial_scale_weights=initial,
        scale_log_file=str(scale_file),
    )


# --- executors ----------------------------------------------------------------------------------
@contextlib.contextmanager
def sampler_of(workers: int | None, scheduler: str | None, scheduler_file: str | None):
    """The pyabc sampler on the executors of sweeps; yields ``(sampler, executor info)``.

    One process (``workers=1``): pyabc's single-core sampler, in this process. A Dask cluster
    (``scheduler``): its workers. Else a local pool of ``workers`` processes (default every
    core), made as sweeps make theirs.
    """
    pyabc = _pyabc()

    if scheduler or scheduler_file:
        client = connect_dask(scheduler, scheduler_file)
        try:
            n = max(1, sum(client.ncores().values()))
            sampler = pyabc.sampler.DaskDistributedSampler(client, client_max_jobs=n)
            yield sampler, {"kind": "dask", "address": client.scheduler.address}
        finally:
            client.close()
        return
    n = cores() if workers is None else int(workers)
    if n == 1:
        yield pyabc.sampler.SingleCoreSampler(), {"kind": "serial", "workers": 1}
        return
    pool = process_pool(n)
    try:
        sampler = pyabc.sampler.ConcurrentFutureSampler(pool, client_max_jobs=n)
        yield sampler, {"kind": "process-pool", "workers": n}
    finally:
        pool.shutdown(wait=False, cancel_futures=True)


# --- running ------------------------------------------------------------------------------------
@dataclass
class InferenceResult:
    """What :func:`infer` wrote.

    Attributes:
        out: The results folder.
        files: Name -> path of every file written.
        generations: Generations in the history.
        runs: Simulation runs used (calibration sample included).
        summary: One row per parameter (mean, median, 95 % interval) of the last generation.
        wall_s: Seconds this call took.
    """

    out: Path
    files: dict[str, Path]
    generations: int
    runs: int
    summary: list[dict]
    wall_s: float


def _guard(content: dict) -> str:
    """The hash a resume compares: the content without the keys that say how far to go."""
    data = copy.deepcopy(content)
    for key in _STOPPING:
        (data.get("inference") or {}).pop(key, None)
    return content_sha256(data)


def _folder(plan: Inference, out_dir, resume: bool) -> Path:
    """The results folder, checked before anything is written there."""
    sc = plan.scenario
    out = resolve_results_folder(out_dir, f"{sc.name}-infer")
    if not resume:
        check_empty(out)
        return out
    manifest = read_manifest(out)
    if not (out / DATABASE).is_file() or manifest is None:
        raise ResultsFolderError(
            f"--resume: {out} holds no inference to continue (no {DATABASE} and manifest.json)"
        )
    if manifest.get("scenario", {}).get("guard") != _guard(sc.resolved()):
        raise ResultsFolderError(
            f"--resume: {out} was written by another scenario (only inference."
            f"{', inference.'.join(_STOPPING)} may change on resume); choose another --out"
        )
    return out


class _Progress:
    """One line per generation on stderr: epsilon, acceptance, ESS, runs, time."""

    def __init__(self, enabled: bool, replicates: int):
        self.enabled, self.replicates, self.t0 = enabled, replicates, time.monotonic()

    def say(self, text: str) -> None:
        if self.enabled:
            print(text, file=sys.stderr, flush=True)

    def generation(self, history, t: int, total: int) -> None:
        pops = history.get_all_populations()
        row = pops[pops["t"] == t].iloc[-1]
        _, w = history.get_distribution(m=0, t=t)
        ess = float(np.sum(w) ** 2 / np.sum(np.square(w)))
        runs = int(history.total_nr_simulations) * self.replicates
        self.say(
            f"generation {t + 1}/{total}: epsilon {row['epsilon']:.4g}, accepted "
            f"{int(row['particles'])}/{int(row['samples'])} "
            f"({row['particles'] / row['samples']:.1%}), ESS {ess:.0f}, {runs} runs, "
            f"{time.monotonic() - self.t0:.0f} s"
        )


def _scale_weights(out: Path, kind: str) -> dict | None:
    """The ``standardised`` distance's weights of generation 0, for a resume."""
    if kind != "standardised":
        return None
    try:
        saved = json.loads((out / SCALES).read_text())
    except (OSError, ValueError):
        raise ResultsFolderError(
            f"--resume: {out / SCALES} (the distance's scales) is missing or unreadable"
        ) from None
    first = saved.get("0", saved.get(0))
    if not isinstance(first, dict):
        raise ResultsFolderError(f"--resume: {out / SCALES} holds no scales of generation 0")
    return first


def _abc(plan: Inference, out: Path, sampler, resume: bool):
    """A pyabc ABCSMC on ``sampler``, new or loaded from the folder's database."""
    pyabc = _pyabc()
    block = plan.block
    initial = _scale_weights(out, block.distance) if resume else None
    abc = pyabc.ABCSMC(
        models=ParticleModel(plan.content, plan.statistics, block.replicates),
        parameter_priors=prior_distribution(plan.priors),
        distance_function=distance_function(block.distance, out / SCALES, initial),
        population_size=block.particles,
        sampler=sampler,
    )
    db = f"sqlite:///{out / DATABASE}"
    if resume:
        abc.load(db, 1)
    else:
        abc.new(db, plan.observed)
    return abc


def _generations(abc, plan: Inference, progress: _Progress) -> None:
    """Run generations until a stopping rule holds (pyabc's ``run``, one line each)."""
    block = plan.block
    history = abc.history
    if history.max_t + 1 >= block.populations:
        return
    budget = np.inf if block.max_runs is None else math.ceil(block.max_runs / block.replicates)
    t = abc.initialize_components_before_run(
        minimum_epsilon=block.final_epsilon or 0.0,
        max_nr_populations=block.populations - (history.max_t + 1),
        min_acceptance_rate=0.0,
        max_total_nr_simulations=budget,
        max_walltime=None,
        min_eps_diff=0.0,
    )
    try:
        while True:
            ret = abc.run_generation(t=t)
            if not ret["successful"]:
                break
            progress.generation(history, t, block.populations)
            if abc.check_terminate(t=t, acceptance_rate=ret["acceptance_rate"]):
                break
            t += 1
    finally:
        history.done()
        abc.sampler.stop()


def infer(
    scenario,
    out_dir=None,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    scheduler_file: str | None = None,
    resume: bool = False,
    overrides=None,
    progress: bool = True,
    plots: bool = True,
) -> InferenceResult:
    """Fit a scenario's ``inference.parameters`` to its observed statistics by ABC-SMC.

    Writes ``posterior.csv`` (``generation, particle, weight``, one column per parameter,
    ``distance``; every generation, rewritten as each one ends), the sampler's database
    ``abc.db``, ``manifest.json``, ``report.md`` and ``figures/`` into the results folder
    (default ``reports/<name>-infer``).

    Args:
        scenario: A scenario file or a loaded scenario.
        out_dir: The results folder.
        workers: Local worker processes (default every core; 1 runs in this process).
        scheduler: A Dask scheduler's address, instead of local processes.
        scheduler_file: A Dask scheduler file, instead of ``scheduler``.
        resume: Continue the inference of ``out_dir`` (its database) to the stopping rule.
        overrides: ``PATH=VALUE`` overrides when ``scenario`` is a file.
        progress: Print a line per generation on stderr.
        plots: Draw the figures.

    Raises:
        ScenarioError: An invalid scenario or inference block (nothing written).
        ResultsFolderError: A folder not empty without ``resume``, or not an inference's.
    """
    t0 = time.monotonic()
    if isinstance(scenario, (str, Path)):
        scenario = load_scenario(str(scenario), list(overrides or []))
    plan = plan_inference(scenario)
    _pyabc()
    out = _folder(plan, out_dir, resume)
    where = (workers, scheduler, scheduler_file)
    abc, files = _infer_locked(plan, out, where, resume, progress, plots)
    return _result(abc.history, plan, out, files, t0)


def _infer_locked(plan, out, where: tuple, resume: bool, progress: bool, plots: bool):
    """``(abc, files)``: the generations sampled on the sampler of ``where``, ``out`` locked.

    ``where``: :func:`sampler_of`'s ``(workers, scheduler, scheduler_file)``.
    """
    started = now()
    manifest = read_manifest(out) if resume else None
    lock = FolderLock(out)
    try:
        np.random.seed(plan.scenario.seed % 2**32)  # pyabc's draws in this process
        with (
            stop_on_signals(),
            sampler_of(*where) as (sampler, info),
        ):
            abc = _abc(plan, out, sampler, resume)
            files = _sample(abc, plan, out, info, manifest, started, progress, plots)
    finally:
        lock.release()
    return abc, files


def _result(history, plan, out: Path, files: dict, t0: float) -> InferenceResult:
    """What :func:`infer` returns, from the sampler's history (``t0``: when it started)."""
    return InferenceResult(
        out=out,
        files=files,
        generations=history.max_t + 1,
        runs=int(history.total_nr_simulations) * plan.block.replicates,
        summary=posterior_summary(history, plan.priors),
        wall_s=time.monotonic() - t0,
    )


def _sample(abc, plan, out, info, earlier, started, progress: bool, plots: bool) -> dict:
    """The generations to the stopping rule, the manifest saying how far they went; the files.

    Stopped (a signal, an error), the outputs of the generations so far are written all the
    same, without figures, and the manifest says ``interrupted``.
    """
    _manifest(out, plan, info, abc.history, earlier, started, "running")
    say = _Progress(progress, plan.block.replicates)
    say.say(
        f"inference {plan.scenario.name}: {len(plan.priors)} parameter(s), "
        f"{len(plan.observed)} statistic(s), {plan.block.particles} particles x "
        f"{plan.block.populations} generations, {plan.block.replicates} run(s) each"
    )
    status = "interrupted"
    try:
        _generations(abc, plan, say)
        status = "complete"
    finally:
        files = write_outputs(out, plan, abc.history, info, plots=plots and status == "complete")
        _manifest(out, plan, info, abc.history, earlier, started, status)
    return files


def _manifest(out, plan, info, history, earlier, started, status) -> None:
    sc = plan.scenario
    content = sc.resolved()
    runs = int(history.total_nr_simulations) * plan.block.replicates
    write_manifest(
        out,
        scenario={
            "name": sc.name,
            "path": sc.source,
            "sha256": sc.sha256,
            "content_sha256": content_sha256(content),
            "guard": _guard(content),
            "content": content,
        },
        executor=info,
        runs={
            "total": runs,
            "ok": runs,
            "failed": 0,
            "generations": int(history.max_t + 1),
            "particles": plan.block.particles,
            "replicates": plan.block.replicates,
        },
        started=(earlier or {}).get("started", started),
        finished=now(),
        resumed=[*(earlier or {}).get("resumed", []), started] if earlier else [],
        status=status,
    )
