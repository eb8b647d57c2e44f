"""The report of ``culture-sim analyse``: ``report.md`` and ``figures/analysis_*.png``.

Figures keep their axes whatever the number of points: interval plots show at most
:data:`~culture_sim.analysis.summary.MAX_SHOWN` points (the lowest and highest means) and grow with
them; designs are drawn as one panel per parameter (facets) of every run's value; intervals come
from :mod:`culture_sim.analysis.summary` and stay inside each measure's bounds.
"""

from __future__ import annotations

import io
import math
from pathlib import Path

import matplotlib
import numpy as np
from scipy import stats

from ..batch.safe_io import subfolder, write_atomic
from ..figures.core import new_figure
from .folder import CENSORED_AT_RUN_LENGTH, WHY_MISSING, Folder, measure_of, missing_values
from .intervals import MIN_BOOTSTRAP_RUNS, N_RESAMPLES
from .summary import MAX_SHOWN, at_bounds

__all__ = ["write_report"]


def _fmt(v, digits: int = 3) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "-"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    return f"{float(v):.{digits}g}"


def _interval(mean, low, high) -> str:
    if isinstance(low, float) and math.isnan(low):
        return _fmt(mean)
    return f"{_fmt(mean)} [{_fmt(low)}, {_fmt(high)}]"


def _bounds(m: str) -> str:
    lo, hi = measure_of(m).bounds
    return f"[{_fmt(lo)}, {'inf' if math.isinf(hi) else _fmt(hi)}]".replace("-inf", "-inf")


def _design_lines(folder: Folder, design) -> list[str]:
    c = folder.content or {}
    reps = c.get("replicates", "?")
    n_points = len(folder.points)
    lines = ["## Design", ""]
    sweep = c.get("sweep") or {}
    if design is not None:
        lines.append(
            f"A **{design.kind}** design: `samples: {design.samples}`, "
            f"{len(design.points)} design points"
            + (
                f", crossed with a grid of {n_points // len(design.points)} sweep points"
                if sweep
                else ""
            )
            + f"; {reps} replicate(s) each, {n_points} points in all. Every point of a design sees "
            "the same seeds in a replicate (common random numbers)."
        )
        lines += ["", "| parameter | range | kind |", "|---|---|---|"]
        for p in design.parameters:
            if p.values is not None:
                rng, kind = ", ".join(str(v) for v in p.values), "values"
            else:
                rng, kind = f"{p.low} .. {p.high}", "integer" if p.integer else "float"
            lines.append(f"| `{p.name}` | {rng} | {kind} |")
    if sweep:
        lines += ["", "Sweep (full grid):", ""]
        lines += [f"- `{k}`: {v}" for k, v in sweep.items()]
    if design is None and not sweep:
        lines.append(f"A single point; {reps} replicate(s).")
    return lines + [""]


def _summary_lines(summary, measures, seed: int) -> list[str]:
    lines = ["## Summary", ""]
    methods = ", ".join(sorted(set(summary["ci_method"]))) if len(summary) else "none"
    lines.append(
        "Mean over the runs of each point with its 95 % interval, inside the measure's bounds: "
        f"Student's t below {MIN_BOOTSTRAP_RUNS} runs (a bootstrap of fewer runs is too "
        f"narrow), a BCa bootstrap ({N_RESAMPLES:,} resamples, seed {seed}) from "
        f"{MIN_BOOTSTRAP_RUNS} runs on, none for one run; `ci_method` in `summary.csv` says "
        f"which (here: {methods}). Every column in `summary.csv`."
    )
    lines.append("")
    wide = {m: summary[summary["measure"] == m].set_index("point_id") for m in measures}
    first = wide[measures[0]]
    pids = list(first.index)
    note = ""
    if len(pids) > MAX_SHOWN:
        order = first["mean"].sort_values(kind="stable").index.tolist()
        half = MAX_SHOWN // 2
        pids = order[:half] + order[-half:]
        note = (
            f"{len(first)} points: the {half} lowest and {half} highest means of "
            f"`{measures[0]}` are shown (all in `summary.csv`)."
        )
    shown = measures[:6]
    lines.append("| point | n | " + " | ".join(f"`{m}`" for m in shown) + " |")
    lines.append("|---|---|" + "---|" * len(shown))
    for pid in pids:
        row = first.loc[pid]
        cells = [
            _interval(
                wide[m].loc[pid, "mean"], wide[m].loc[pid, "ci_low"], wide[m].loc[pid, "ci_high"]
            )
            for m in shown
        ]
        lines.append(f"| {pid}: {row['label']} | {int(row['n'])} | " + " | ".join(cells) + " |")
    if note:
        lines += ["", note]
    if len(measures) > len(shown):
        lines += ["", "More measures in `summary.csv`: " + ", ".join(measures[len(shown) :]) + "."]
    return lines + [""]


def _seeds_line(folder: Folder) -> str:
    """What the p-values assume about the runs' seeds."""
    if folder.shared_seeds:
        return (
            "Replicates share seeds across points (common random numbers: replicate r of "
            "every design point runs with the same seed), so the runs of different points are "
            "paired, not independent: two points whose runs share seeds replicate by "
            "replicate are compared on the per-replicate differences (`paired` true in "
            "`comparisons.csv`: Student's t interval of their mean below "
            f"{MIN_BOOTSTRAP_RUNS} pairs, BCa from there on, and Wilcoxon's signed-rank test; "
            "the other pairs, if any, as independent samples)."
        )
    return (
        "Every point's runs have their own seeds: the samples are independent (Welch's t "
        f"interval of the difference below {MIN_BOOTSTRAP_RUNS} runs, BCa from there on, and "
        "the Mann-Whitney test)."
    )


def _rank_effects(folder: Folder, design, measures) -> list[str]:
    """Spearman correlations of each numeric designed parameter with each measure."""
    numeric = [p for p in design.parameters if p.values is None] if design else []
    if not numeric:
        return []
    runs = folder.runs.merge(folder.points, on="point_id", how="left")
    rows = []
    for m in measures:
        for p in numeric:
            x = runs[p.name].astype(float).to_numpy()
            y = runs[m].to_numpy(float)
            ok = ~(np.isnan(x) | np.isnan(y))
            if ok.sum() < 3 or np.ptp(y[ok]) == 0:
                continue
            rho, pv = stats.spearmanr(x[ok], y[ok])
            rows.append((abs(rho), m, p.name, rho, pv))
    rows.sort(reverse=True)
    lines = [
        "Rank correlation (Spearman) of each numeric parameter with each measure, over the "
        "runs, largest first:",
        "",
        "| measure | parameter | rho | p |",
        "|---|---|---|---|",
    ]
    lines += [f"| `{m}` | `{p}` | {_fmt(r)} | {_fmt(pv, 2)} |" for _, m, p, r, pv in rows[:12]]
    return lines + ["", _seeds_line(folder), ""]


def _effect_lines(folder, design, measures, comps, sens) -> list[str]:
    """The largest effects: the design's indices (or ranks), then the pairs of points."""
    lines = ["## Largest effects", ""]
    if sens is not None and len(sens):
        lines += _sensitivity_lines(sens, measures)
    elif design is not None and design.kind != "grid":
        lines += _rank_effects(folder, design, measures)
    pairs_matter = design is None or design.kind == "grid"  # drawn points: see the above
    if pairs_matter and comps is not None and len(comps) and comps["p_value"].notna().any():
        lines += _pair_lines(folder, comps)
    if len(lines) == 2:
        lines += ["No effects to show (a single point, or a single run per point).", ""]
    return lines


def _sensitivity_lines(sens, measures) -> list[str]:
    """The Sobol indices or Morris effects of each measure, largest first."""
    if (sens["method"] == "sobol").any():
        lines = [
            "Sobol indices (Saltelli's scheme, SALib): `S1` the share of the variance of "
            "the measure due to the parameter alone, `ST` including its interactions; "
            "95 % bootstrap intervals, as estimated (an index is in [0, 1] and S1 <= ST: "
            "`warning` says where an estimate is implausible beyond its interval). Every "
            "row in `sensitivity.csv`.",
            "",
            "| measure | parameter | S1 | ST | warning |",
            "|---|---|---|---|---|",
        ]
        for m in measures:
            sub = sens[sens["measure"] == m].sort_values("ST", ascending=False)
            for r in sub.itertuples():
                lines.append(
                    f"| `{m}` | `{r.parameter}` | {_interval(r.S1, r.S1_low, r.S1_high)} "
                    f"| {_interval(r.ST, r.ST_low, r.ST_high)} | {r.warning or ''} |"
                )
    else:
        lines = [
            "Morris elementary effects (SALib): `mu_star` the mean absolute change of the "
            "measure when the parameter moves across its range, `sigma` their spread "
            "(non-linearity and interactions); 95 % intervals.",
            "",
            "| measure | parameter | mu_star | sigma | warning |",
            "|---|---|---|---|---|",
        ]
        for m in measures:
            sub = sens[sens["measure"] == m].sort_values("mu_star", ascending=False)
            for r in sub.itertuples():
                lines.append(
                    f"| `{m}` | `{r.parameter}` "
                    f"| {_interval(r.mu_star, r.mu_star_low, r.mu_star_high)} "
                    f"| {_fmt(r.sigma)} | {r.warning or ''} |"
                )
    missing = [m for m in measures if m not in set(sens["measure"])]
    if missing:
        lines += [
            "",
            "No indices for " + ", ".join(f"`{m}`" for m in missing) + ": the measure is "
            "the same at every point, or some point has no value (a failed run, or a "
            "measure that is empty in some runs: see Missing values).",
        ]
    return lines + [""]


def _pair_lines(folder: Folder, comps) -> list[str]:
    """The pairs of points with the largest Cliff's delta (at most 12)."""
    top = comps.dropna(subset=["cliffs_delta"]).copy()
    top["size"] = top["cliffs_delta"].abs()
    top = top.sort_values(["size", "p_holm"], ascending=[False, True]).head(12)
    lines = [
        "Pairs of points, largest effect first (Cliff's delta = P(a > b) - P(a < b); "
        "p-values of the test in `comparisons.csv`'s `test` column with Holm's correction "
        "over each measure's pairs; every pair in `comparisons.csv`, its interval's "
        "method in `ci_method`). " + _seeds_line(folder),
        "",
        "| measure | a | b | mean a - b [95 %] | delta | p (Holm) |",
        "|---|---|---|---|---|---|",
    ]
    for r in top.itertuples():
        lines.append(
            f"| `{r.measure}` | {r.label_a} | {r.label_b} | "
            f"{_interval(r.difference, r.ci_low, r.ci_high)} | {_fmt(r.cliffs_delta, 2)} "
            f"| {_fmt(r.p_holm, 2)} |"
        )
    return lines + [""]


def _missing_lines(folder: Folder, design, measures) -> list[str]:
    """Measures empty in some runs: how many, why, and how each table treats them."""
    found = missing_values(folder, measures)
    if not found:
        return []
    indices = design is not None and design.kind in ("sobol", "morris")
    lines = ["## Missing values", ""]
    for m, k, n in found:
        why = WHY_MISSING.get(m, "the measure does not apply to these runs, or was not recorded")
        text = (
            f"- `{m}`: empty in {k} of {n} runs ({why}). `summary.csv` averages the runs "
            "that have a value (its `n`)"
        )
        if indices and m in CENSORED_AT_RUN_LENGTH:
            text += (
                "; `sensitivity.csv` counts an empty one as the run's length in exposures "
                "(censored at the run length: the indices describe the time capped there)"
            )
        elif indices:
            text += (
                "; `sensitivity.csv` averages each point's runs that have a value, and a point "
                "without any leaves the measure with no indices"
            )
        lines.append(text + ".")
    return lines + [""]


def _bound_lines(folder: Folder, measures) -> list[str]:
    """Measures at one of their bounds in most runs: the ranges saturate them."""
    found = at_bounds(folder, measures)
    if not found:
        return []
    lines = ["## Measures at a bound", ""]
    for m, bound, k, n in found:
        lines.append(
            f"- `{m}` sits at its bound {bound} in {100 * k / n:.0f} % of the runs ({k} of {n})."
        )
    lines += [
        "",
        "A measure at a bound in most runs is saturated by the settings: its differences, "
        "intervals and indices say little about the parameters. In a sweep or design, narrow "
        "the range that drives it there (docs/designs.md, ranges that saturate a measure).",
    ]
    return lines + [""]


# --- figures --------------------------------------------------------------------------------
def _interval_figure(summary, m: str):
    sub = summary[summary["measure"] == m].dropna(subset=["mean"])
    if sub.empty:
        return None
    sub = sub.sort_values("mean", kind="stable")
    title = f"{m}: mean and 95 % interval per point"
    if len(sub) > MAX_SHOWN:
        half = MAX_SHOWN // 2
        sub = sub.iloc[list(range(half)) + list(range(len(sub) - half, len(sub)))]
        title += f" (the {half} lowest and highest of {len(summary[summary['measure'] == m])})"
    fig, ax = new_figure(width=7.0, height=1.2 + 0.26 * len(sub))
    y = np.arange(len(sub))
    mean = sub["mean"].to_numpy(float)
    low = np.where(sub["ci_low"].isna(), mean, sub["ci_low"].to_numpy(float))
    high = np.where(sub["ci_high"].isna(), mean, sub["ci_high"].to_numpy(float))
    ax.errorbar(mean, y, xerr=[mean - low, high - mean], fmt="o", ms=4, capsize=2, lw=1)
    ax.set_yticks(y, [str(t) for t in sub["label"]], fontsize=7)
    lo, hi = measure_of(m).bounds
    left, right = ax.get_xlim()
    ax.set_xlim(max(left, lo), min(right, hi))
    ax.set_xlabel(m)
    ax.grid(alpha=0.3, axis="x")
    ax.set_title(title, fontsize=9)
    return fig


def _design_figure(folder: Folder, design, m: str):
    params = list(design.parameters)
    runs = folder.runs.merge(folder.points, on="point_id", how="left")
    y = runs[m].to_numpy(float)
    if np.isnan(y).all():
        return None
    ncols = min(len(params), 4)
    nrows = -(-len(params) // ncols)
    fig, axes = new_figure(
        nrows, ncols, width=3.2 * ncols + 0.5, height=2.6 * nrows + 0.6, squeeze=False
    )
    for ax in axes.ravel()[len(params) :]:
        ax.set_visible(False)
    lo, hi = measure_of(m).bounds
    for k, p in enumerate(params):
        ax = axes.ravel()[k]
        if p.values is not None:
            texts = [str(v) for v in p.values]
            code = {t: j for j, t in enumerate(texts)}
            col = runs[p.name].astype(str).map(lambda s, code=code: _category(s, code))
            jitter = np.random.default_rng(k).uniform(-0.15, 0.15, len(col))
            ax.scatter(col.to_numpy(float) + jitter, y, s=6, alpha=0.5)
            ax.set_xticks(range(len(texts)), [t[:12] for t in texts], fontsize=7)
        elif p.integer:  # a few integers: jittered columns, one tick each
            jitter = np.random.default_rng(k).uniform(-0.15, 0.15, len(runs))
            ax.scatter(runs[p.name].astype(float) + jitter, y, s=6, alpha=0.5)
            if p.high - p.low <= 20:
                ax.set_xticks(range(int(p.low), int(p.high) + 1))
        else:
            ax.scatter(runs[p.name].astype(float), y, s=6, alpha=0.5)
        ax.set_xlabel(p.name, fontsize=8)
        if k % ncols == 0:
            ax.set_ylabel(m, fontsize=8)
        bottom, top = ax.get_ylim()
        ax.set_ylim(max(bottom, lo), min(top, hi))
        ax.grid(alpha=0.3)
    fig.suptitle(f"{m} of every run against each parameter", fontsize=10)
    return fig


def _category(text: str, code: dict) -> float:
    if text in code:
        return float(code[text])
    for t, j in code.items():  # bools read back as True/False text
        if t.lower() == text.lower():
            return float(j)
    return float("nan")


def _sensitivity_figure(sens, measures):
    if sens is None or sens.empty:
        return None
    ms = [m for m in measures if m in set(sens["measure"])]
    if not ms:
        return None
    ncols = min(len(ms), 3)
    nrows = -(-len(ms) // ncols)
    fig, axes = new_figure(
        nrows, ncols, width=3.8 * ncols + 0.5, height=2.8 * nrows + 0.6, squeeze=False
    )
    for ax in axes.ravel()[len(ms) :]:
        ax.set_visible(False)
    sobol = (sens["method"] == "sobol").any()
    for k, m in enumerate(ms):
        ax = axes.ravel()[k]
        sub = sens[sens["measure"] == m]
        x = np.arange(len(sub))
        if sobol:
            for j, (col, name) in enumerate((("S1", "S1"), ("ST", "ST"))):
                v = sub[col].to_numpy(float)
                err = [
                    v - sub[f"{col}_low"].to_numpy(float),
                    sub[f"{col}_high"].to_numpy(float) - v,
                ]
                ax.bar(x + (j - 0.5) * 0.38, v, 0.38, yerr=np.abs(err), capsize=2, label=name)
            ax.set_ylim(min(0.0, ax.get_ylim()[0]), max(1.0, ax.get_ylim()[1]))
        else:
            v = sub["mu_star"].to_numpy(float)
            err = [v - sub["mu_star_low"].to_numpy(float), sub["mu_star_high"].to_numpy(float) - v]
            ax.bar(x, v, 0.6, yerr=np.abs(err), capsize=2, label="mu*")
        ax.set_xticks(x, [p.rsplit(".", 1)[-1] for p in sub["parameter"]], fontsize=7, rotation=20)
        ax.set_title(m, fontsize=9)
        ax.grid(alpha=0.3, axis="y")
        if k == 0:
            ax.legend(fontsize=7)
    fig.suptitle("sensitivity indices (95 % intervals)", fontsize=10)
    return fig


def write_report(
    folder: Folder, design, measures, summary, comps, sens, seed: int
) -> dict[str, Path]:
    """Draw the figures and write ``report.md``; return the files."""
    out = folder.path
    figures = _save_figures(folder, design, measures, summary, sens)
    lines = _header_lines(folder, seed)
    lines += _design_lines(folder, design)
    lines += ["## Measures", "", "| measure | bounds | meaning |", "|---|---|---|"]
    lines += [f"| `{m}` | {_bounds(m)} | {measure_of(m).meaning} |" for m in measures]
    lines.append("")
    lines += _summary_lines(summary, measures, seed)
    lines += _missing_lines(folder, design, measures)
    lines += _bound_lines(folder, measures)
    lines += _effect_lines(folder, design, measures, comps, sens)
    if figures:
        lines += ["## Figures", ""]
        for name, path in figures:
            lines += [f"![{name}]({path.relative_to(out).as_posix()})", ""]
    report = out / "report.md"
    write_atomic(report, "\n".join(lines).rstrip() + "\n", sync=False)
    files = {"report": report}
    files.update({name: path for name, path in figures})
    return files


def _save_figures(folder: Folder, design, measures, summary, sens) -> list[tuple[str, Path]]:
    """Draw and write the report's figures into ``figures/``: ``[(name, path)]``."""
    matplotlib.use("Agg", force=False)
    figures: list[tuple[str, Path]] = []

    def save(fig, name: str) -> None:
        if fig is None:
            return
        path = subfolder(folder.path, "figures") / f"{name}.png"  # a real folder, never a link
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=110)
        write_atomic(path, buf.getvalue(), sync=False)
        figures.append((name, path))

    save(_sensitivity_figure(sens, measures), "analysis_sensitivity")
    for m in measures:
        if design is not None and design.kind != "grid":
            save(_design_figure(folder, design, m), f"analysis_{m}")
        else:
            save(_interval_figure(summary, m), f"analysis_{m}")
    return figures


def _header_lines(folder: Folder, seed: int) -> list[str]:
    """The report's title, what it covers and, for a folder not finished, a note."""
    out, c = folder.path, folder.content or {}
    lines = [
        f"# Analysis of {c.get('name', out.name)}",
        "",
        f"Results folder `{out}`: {len(folder.runs)} completed run(s)"
        + (f", {folder.failed} failed (left out)" if folder.failed else "")
        + f", {len(folder.points)} point(s). Written by `culture-sim analyse` from the folder "
        f"alone (seed {seed}); the tables beside this file hold every number.",
        "",
    ]
    if folder.state:
        resume = (
            f" Complete it with `culture-sim run SCENARIO --out {out} --resume`, then analyse "
            "it again."
            if folder.state.startswith("incomplete")
            else ""
        )
        lines += [
            f"**Note:** {folder.state}; the numbers below cover the runs recorded.{resume}",
            "",
        ]
    return lines
