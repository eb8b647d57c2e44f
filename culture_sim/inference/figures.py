"""The figures of an inference: marginal posteriors with their priors, pairs, epsilon.

- ``posterior_marginals.png``: per parameter, the last generation's weighted particles
  (a weighted Gaussian kernel density, scipy) over the prior's density, with the 95 %
  interval (densities of ``log10`` of the value for a loguniform prior);
- ``posterior_pairs.png``: every pair of parameters (particles sized by weight), marginals on
  the diagonal;
- ``epsilon.png``: epsilon and the acceptance rate by generation.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy import stats

from ..batch.safe_io import write_atomic
from ..figures.core import new_figure, png_bytes

__all__ = ["draw_figures"]


def _log(prior) -> bool:
    return prior.prior == "loguniform"


def _prior_pdf(prior, u: np.ndarray) -> np.ndarray:
    """The prior's density at ``u`` (``log10`` of the value for a loguniform prior)."""
    if prior.prior == "loguniform":
        return np.full_like(u, 1 / (np.log10(prior.high) - np.log10(prior.low)))
    if prior.prior == "uniform":
        return stats.uniform(prior.low, prior.high - prior.low).pdf(u)
    a, b = (prior.low - prior.mean) / prior.sd, (prior.high - prior.mean) / prior.sd
    return stats.truncnorm(a, b, loc=prior.mean, scale=prior.sd).pdf(u)


def _marginal(ax, path, prior, x, w, summary) -> None:
    """Weighted kernel density of the particles over the prior's density.

    On a ``log10`` axis for a loguniform prior (both are then densities of ``log10`` value).
    """
    log = _log(prior)
    lo, hi = (np.log10(prior.low), np.log10(prior.high)) if log else (prior.low, prior.high)
    u = np.log10(x) if log else x
    grid = np.linspace(lo, hi, 200)
    ax.plot(grid, _prior_pdf(prior, grid), color="0.5", ls="--", label="prior")
    if np.unique(u).size > 1:
        density = stats.gaussian_kde(u, weights=w)(grid)
        ax.fill_between(grid, density, color="C0", alpha=0.35, label="posterior")
        ax.plot(grid, density, color="C0")
    else:
        ax.axvline(u[0], color="C0", label="posterior")
    ends = [summary["low"], summary["high"], summary["median"]]
    low, high, median = np.log10(ends) if log else ends
    ax.axvspan(low, high, color="C0", alpha=0.1, label="95 % interval")
    ax.axvline(median, color="C0", lw=1)
    ax.set_xlim(lo, hi)
    ax.set_xlabel(f"log10 {path}" if log else path)
    ax.set_ylabel("density")


def draw_figures(folder: Path, plan, history, summaries: list[dict], gens) -> dict[str, Path]:
    """Draw the three figures into ``folder`` (made already); return ``{name: path}``."""
    frame, w = history.get_distribution(m=0, t=history.max_t)
    w = np.asarray(w, dtype=float)
    summaries = {r["parameter"]: r for r in summaries}
    fig = _marginals_figure(plan, frame, w, summaries, history.max_t)
    files = {"marginals": _save(fig, folder / "posterior_marginals.png")}
    fig = _pairs_figure(plan, frame, w, summaries)
    files["pairs"] = _save(fig, folder / "posterior_pairs.png")
    files["epsilon"] = _save(_epsilon_figure(gens), folder / "epsilon.png")
    return files


def _marginals_figure(plan, frame, w: np.ndarray, summaries: dict, generation: int):
    """Each parameter's posterior (generation ``generation``) over its prior."""
    paths = list(plan.priors)
    fig, axes = new_figure(1, len(paths), width=4.2 * len(paths), height=3.4, squeeze=False)
    for ax, path in zip(axes[0], paths, strict=True):
        prior = plan.priors[path]
        _marginal(ax, path, prior, frame[path].to_numpy(float), w, summaries[path])
    axes[0][0].legend(fontsize=8)
    fig.suptitle(f"{plan.scenario.name}: posterior (generation {generation}) and prior")
    return fig


def _pairs_figure(plan, frame, w: np.ndarray, summaries: dict):
    """The posterior's particles for each pair of parameters, the marginals on the diagonal."""
    paths = list(plan.priors)
    n = len(paths)
    fig, axes = new_figure(n, n, width=3.2 * n, height=3.2 * n, squeeze=False)
    sizes = 4 + 60 * w / w.max()
    for i, pi in enumerate(paths):
        for j, pj in enumerate(paths):
            ax = axes[i][j]
            prior_i, prior_j = plan.priors[pi], plan.priors[pj]
            if i == j:
                _marginal(ax, pi, prior_i, frame[pi].to_numpy(float), w, summaries[pi])
                continue
            ax.scatter(frame[pj], frame[pi], s=sizes, alpha=0.5, color="C0", lw=0)
            ax.set_xlim(prior_j.low, prior_j.high)
            ax.set_ylim(prior_i.low, prior_i.high)
            if _log(prior_j):
                ax.set_xscale("log")
            if _log(prior_i):
                ax.set_yscale("log")
            ax.set_xlabel(pj)
            ax.set_ylabel(pi)
    fig.suptitle("posterior pairs (point size: weight)")
    return fig


def _epsilon_figure(gens):
    """Each generation's epsilon and acceptance rate."""
    fig, ax = new_figure(width=5.5, height=3.4)
    ax.plot(gens["generation"], gens["epsilon"], "o-", color="C0")
    ax.set_ylim(0, None)
    ax.set_xlabel("generation")
    ax.set_ylabel("epsilon", color="C0")
    ax.set_xticks(list(gens["generation"]))
    twin = ax.twinx()
    twin.plot(gens["generation"], gens["acceptance_rate"], "s--", color="C1")
    twin.set_ylabel("acceptance rate", color="C1")
    twin.set_ylim(0, 1.05)
    ax.set_title("epsilon and acceptance by generation")
    return fig


def _save(fig, path: Path) -> Path:
    return write_atomic(path, png_bytes(fig))
