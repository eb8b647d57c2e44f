"""What an inference writes: ``posterior.csv``, ``report.md`` and its figures.

Posterior summaries are those of the last generation's weighted particles: the weighted mean,
the weighted median and the equal-tailed 95 % credible interval (the weighted 2.5 % and
97.5 % quantiles, pyabc's :func:`~pyabc.weighted_statistics.weighted_quantile`: the sorted
particles placed at their cumulative weight less half their own, linear in between, clamped
outside), and the effective sample size ``(sum w)^2 / sum w^2``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from ..batch.safe_io import subfolder, write_atomic
from .figures import draw_figures

__all__ = ["posterior_frame", "posterior_summary", "generations_frame", "write_outputs"]

#: The credible level of the reported intervals.
LEVEL = 0.95


def posterior_frame(history, paths):
    """Every generation's particles: ``generation, particle, weight``, parameters, ``distance``.

    Weights sum to 1 in each generation; ``particle`` counts from 0 in each.
    """
    rows = []
    for t in range(history.max_t + 1):
        population = history.get_population(t=t)
        for k, p in enumerate(population.particles):
            rows.append(
                {
                    "generation": t,
                    "particle": k,
                    "weight": float(p.weight),
                    **{path: float(p.parameter[path]) for path in paths},
                    "distance": float(p.distance),
                }
            )
    columns = ["generation", "particle", "weight", *paths, "distance"]
    return pd.DataFrame(rows, columns=columns)


def generations_frame(history, replicates: int):
    """One row per generation: epsilon, particles, evaluations, runs, acceptance rate, ESS."""
    from pyabc.weighted_statistics import effective_sample_size  # the [inference] extra

    pops = history.get_all_populations()
    rows = []
    for _, row in pops[pops["t"] >= 0].iterrows():
        _, w = history.get_distribution(m=0, t=int(row["t"]))
        rows.append(
            {
                "generation": int(row["t"]),
                "epsilon": float(row["epsilon"]),
                "particles": int(row["particles"]),
                "evaluations": int(row["samples"]),
                "runs": int(row["samples"]) * replicates,
                "acceptance_rate": float(row["particles"]) / float(row["samples"]),
                "ess": float(effective_sample_size(np.asarray(w))),
            }
        )
    return pd.DataFrame(rows)


def calibration_runs(history, replicates: int) -> int:
    """Runs of the calibration sample from the prior (0 if none was needed)."""
    pops = history.get_all_populations()
    return int(pops.loc[pops["t"] < 0, "samples"].sum()) * replicates


def posterior_summary(history, priors: dict) -> list[dict]:
    """Per parameter: prior, posterior mean, median, 95 % interval and ESS (last generation)."""
    from pyabc.weighted_statistics import effective_sample_size, weighted_quantile  # [inference]

    if history.max_t < 0:
        return []
    frame, w = history.get_distribution(m=0, t=history.max_t)
    w = np.asarray(w, dtype=float)
    tail = (1 - LEVEL) / 2
    out = []
    for path, prior in priors.items():
        x = frame[path].to_numpy(dtype=float)
        out.append(
            {
                "parameter": path,
                "prior": _prior_text(prior),
                "mean": float(np.sum(w * x) / np.sum(w)),
                "median": float(weighted_quantile(x, w, alpha=0.5)),
                "low": float(weighted_quantile(x, w, alpha=tail)),
                "high": float(weighted_quantile(x, w, alpha=1 - tail)),
                "ess": float(effective_sample_size(w)),
            }
        )
    return out


def _prior_text(prior) -> str:
    if prior.prior == "normal":
        return f"normal({prior.mean:g}, {prior.sd:g}) on [{prior.low:g}, {prior.high:g}]"
    return f"{prior.prior} on [{prior.low:g}, {prior.high:g}]"


def write_outputs(out: Path, plan, history, info: dict, *, plots: bool = True) -> dict:
    """Write ``posterior.csv``, ``report.md`` and (``plots``) the figures; return their paths."""
    paths = list(plan.priors)
    files = {"posterior": out / "posterior.csv", "database": out / "abc.db"}
    write_atomic(files["posterior"], posterior_frame(history, paths).to_csv(index=False))
    files["report"] = out / "report.md"
    write_atomic(files["report"], report_text(plan, history, info))
    if plots and history.max_t >= 0:
        folder = subfolder(out, "figures")
        summary = posterior_summary(history, plan.priors)
        gens = generations_frame(history, plan.block.replicates)
        files.update(draw_figures(folder, plan, history, summary, gens))
    return files


def _observed_text(plan) -> str:
    block = plan.block
    source = block.observed
    return (
        f"Observed data: `{source}`. The observed statistics are the means over its "
        f"{plan.observed_runs} run(s) (the `ok` rows of its runs.csv, or the rows of a CSV); "
        f"each particle's statistics are the means over its {block.replicates} run(s) at the "
        "particle's settings."
    )


def report_text(plan, history, info: dict) -> str:
    """``report.md``: the posterior, the runs used and each generation's acceptance."""
    sc, block = plan.scenario, plan.block
    gens = generations_frame(history, block.replicates)
    calibration = calibration_runs(history, block.replicates)
    runs = int(history.total_nr_simulations) * block.replicates
    lines = [
        f"# Inference: {sc.name}",
        "",
        f"ABC-SMC (pyabc): {block.particles} particles per generation, "
        f"{len(gens)} of at most {block.populations} generations, distance `{block.distance}`, "
        f"on {info.get('kind')}"
        + (f" ({info['workers']} worker(s))" if info.get("workers") else "")
        + ".",
        "",
        _observed_text(plan),
        "",
        "| statistic | observed |",
        "|---|---|",
        *[f"| `{k}` | {v:.4g} |" for k, v in plan.observed.items()],
        "",
        "## Posterior (last generation, 95 % credible intervals)",
        "",
        *_posterior_table(posterior_summary(history, plan.priors)),
        "",
        f"Runs used: {runs} ({calibration} of them for the calibration sample from the "
        "prior, which scales the distance).",
        "",
        "## Generations",
        "",
        *_generations_table(gens),
        "",
        "Files: `posterior.csv` (every generation's particles, weights summing to 1 per "
        "generation), `abc.db` (the sampler's history; `culture-sim infer --resume` continues "
        "from it), `figures/`.",
        "",
    ]
    return "\n".join(lines)


def _posterior_table(summary: list[dict]) -> list[str]:
    """The rows of ``posterior_summary`` as a markdown table."""
    return [
        "| parameter | prior | mean | median | 95 % interval | ESS |",
        "|---|---|---|---|---|---|",
        *(
            f"| `{r['parameter']}` | {r['prior']} | {r['mean']:.4g} | {r['median']:.4g} | "
            f"[{r['low']:.4g}, {r['high']:.4g}] | {r['ess']:.0f} |"
            for r in summary
        ),
    ]


def _generations_table(gens) -> list[str]:
    """Each generation's epsilon, acceptance, runs and ESS (``generations_frame``), a table."""
    return [
        "| generation | epsilon | accepted / evaluated | acceptance rate | runs | ESS |",
        "|---|---|---|---|---|---|",
        *(
            f"| {int(g['generation'])} | {g['epsilon']:.4g} | {int(g['particles'])} / "
            f"{int(g['evaluations'])} | {g['acceptance_rate']:.1%} | {int(g['runs'])} | "
            f"{g['ess']:.0f} |"
            for _, g in gens.iterrows()
        ),
    ]
