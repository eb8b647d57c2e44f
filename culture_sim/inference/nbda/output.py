"""The results of ``culture-sim nbda``: ``nbda.csv``, ``nbda.md`` and ``nbda_profile.png``.

:func:`run_nbda` reads the data, fits OADA and TADA per group and writes the three files, each
whole (:func:`write_results`).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ...batch.safe_io import write_atomic
from ...figures.core import png_bytes
from .data import Dataset, folder_diffusions, read_user_data
from .model import COLUMNS, DROP_95, Fit, fit

__all__ = ["FIGURE", "run_nbda", "write_results", "profile_figure"]

#: The figure of the profile likelihoods.
FIGURE = "nbda_profile.png"


def _text(x, digits: int = 4) -> str:
    if x is None:
        return "-"
    if isinstance(x, float) and not math.isfinite(x):
        return "inf" if x > 0 else ("-inf" if x < 0 else "nan")
    return f"{x:.{digits}g}" if isinstance(x, float) else str(x)


def _verdict(f: Fit) -> str:
    delta = f.aicc_asocial - f.aicc
    if not math.isfinite(delta):
        return "too few acquisitions for AICc"
    weight = 1.0 / (1.0 + math.exp(-min(delta, 700.0) / 2))
    if delta > 2:
        which = "social transmission is supported"
    elif delta < -2:
        which = "the asocial model is better supported"
    else:
        which = "no clear difference"
    return f"{which} (delta AICc {delta:.2f}, Akaike weight of the social model {weight:.3f})"


_MEANING = """\
## What `s` means

A naive individual `i` acquires at the rate `lambda0 * (1 + s * C_i(t))`, where `C_i(t)` is the
summed weight of the edges from individuals that already know the behaviour to `i`. `s` is
how many times the baseline (asocial) rate each unit of that connection adds: `s = 0` is
independent (asocial) learning; `1 + s` is how much faster an individual learns with one unit
of connection to knowledgeable individuals than with none. `s = inf` means no acquisition
without such a connection is detectable (the baseline goes to 0; TADA then gives the social
rate `lambda0 * s`). OADA uses the order of acquisition only; TADA also the times, with a
constant baseline `lambda0` (per unit of time).
"""

_METHOD = """\
## Method

Maximum likelihood (scipy.optimize), the interval of `s` from the profile likelihood (the `s`
within chi-squared(1, 0.95) / 2 = {drop:.3f} log-likelihood units of the maximum, TADA's
maximised over `lambda0` at each `s`), AICc with the number of acquisition events as the
sample size (OADA: 1 parameter against 0; TADA: 2 against 1). Diffusions of a group are
pooled (one `s` and one `lambda0`). TADA is in discrete time: the observation is cut at every
recorded time (in a results folder: at every exposure), the rates of an interval are those of
the network at its start, and an individual recorded at `t_k` acquired somewhere in
`(t_(k-1), t_k]`. Individuals recorded at the same time are tied: none of them learned from
another, and OADA gives the group the probability of any of its orders (`d!` times Efron's
approximation of their mean, exact when the tied have the same rate).
"""


def _markdown(data: Dataset, fits: dict[str, list[Fit]], figure: bool) -> str:
    lines = ["# Network-based diffusion analysis", "", f"Data: {data.source}.", ""]
    lines += [f"- {n}" for n in data.notes] + [""]
    for group, rows in fits.items():
        if group:
            lines += [f"## {data.group_column} {group}", ""]
        lines += [
            "| model | s | 95 % interval | lambda0 | log-likelihood | AICc | AICc asocial | n |",
            "|---|---|---|---|---|---|---|---|",
        ]
        for f in rows:
            lines.append(
                f"| {f.model} | {_text(f.s)} | [{_text(f.s_low)}, {_text(f.s_high)}] | "
                f"{_text(f.lambda0)} | {_text(f.log_likelihood, 6)} | {_text(f.aicc, 6)} | "
                f"{_text(f.aicc_asocial, 6)} | {f.n} |"
            )
        lines.append("")
        for f in rows:
            extra = (
                f"; social rate lambda0 * s = {_text(f.social_rate)}"
                if f.social_rate is not None
                else ""
            )
            lines.append(f"- {f.model.upper()}: {_verdict(f)}{extra}.")
        lines.append("")
    if figure:
        lines += [f"![The profile log-likelihood of s, its 95 % interval]({FIGURE})", ""]
    lines += [_MEANING, _METHOD.format(drop=DROP_95)]
    return "\n".join(lines)


def write_results(out, data: Dataset, fits: dict[str, list[Fit]], plots: bool = True) -> list[Path]:
    """Write ``nbda.csv``, ``nbda.md`` and (``plots``) ``nbda_profile.png`` into ``out``.

    Everything is made first, then each file written whole (a temporary renamed over it,
    never through a link planted in the folder): a failure leaves no file half-written.
    """

    def cell(value) -> str:  # as the results tables write numbers: repr, empty for None
        return (
            "" if value is None else repr(float(value)) if isinstance(value, float) else str(value)
        )

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    columns = ([data.group_column] if len(fits) > 1 else []) + list(COLUMNS)
    lines = [",".join(columns)]
    for group, rows in fits.items():
        for f in rows:
            values = ([group] if len(fits) > 1 else []) + [f.row()[c] for c in COLUMNS]
            lines.append(",".join(cell(v) for v in values))
    figure = profile_figure(fits) if plots else None
    files = {
        "nbda.csv": ("\n".join(lines) + "\n").encode(),
        "nbda.md": _markdown(data, fits, figure is not None).encode(),
    }
    if figure is not None:
        files[FIGURE] = figure
    return [write_atomic(out / name, content) for name, content in files.items()]


def run_nbda(
    folder=None,
    *,
    acquisitions=None,
    network=None,
    out=None,
    end: float | None = None,
    undirected: bool = False,
    ties: str | None = None,
    plots: bool = True,
) -> list[Path]:
    """``culture-sim nbda``: read the data, fit OADA and TADA, write the results.

    The results are nbda.csv, nbda.md and (``plots``) the figure of the profile likelihoods.

    ``ties`` (``apart`` or ``together``, see :class:`Diffusion`) defaults to ``together`` for
    a results folder and ``apart`` (the standard model) for other data.

    Raises:
        ScenarioError: Bad input (nothing is written).
    """
    if folder is not None:
        data = folder_diffusions(folder, ties or "together")
    else:
        data = read_user_data(
            acquisitions, network, end=end, undirected=undirected, ties=ties or "apart"
        )
    fits = {group: fit(diffusions) for group, diffusions in data.groups.items()}
    return write_results(out if out is not None else data.out, data, fits, plots)


def profile_figure(fits: dict[str, list[Fit]]) -> bytes | None:
    """``nbda_profile.png``: each model's profile log-likelihood of ``s``, its 95 % interval."""
    from matplotlib.figure import Figure  # matplotlib only to draw

    panels = [(g, f) for g, rows in fits.items() for f in rows if f.profile is not None]
    if not panels:
        return None
    fig = Figure(figsize=(4.2 * min(len(panels), 4), 3.2 * math.ceil(len(panels) / 4)))
    for k, (group, f) in enumerate(panels):
        ax = fig.add_subplot(math.ceil(len(panels) / 4), min(len(panels), 4), k + 1)
        x, y = f.profile
        ax.plot(1 + x, y - f.log_likelihood, color="C0")  # 1 + s: s = 0 on a log axis
        ax.axhline(-DROP_95, color="0.5", lw=0.8, ls="--")
        for end in (f.s_low, f.s_high):
            if math.isfinite(end):
                ax.axvline(1 + end, color="C1", lw=0.8)
        ax.set_xscale("log")
        ax.set_xlim(1, 1 + x[-1])
        ax.set_ylim(max(float(np.min(y - f.log_likelihood)), -6 * DROP_95), 0.5)
        label = f"{f.model.upper()}" + (f", point {group}" if group else "")
        ax.set_title(
            f"{label}: s = {_text(f.s, 3)} [{_text(f.s_low, 3)}, {_text(f.s_high, 3)}]", fontsize=8
        )
        ax.set_xlabel("1 + s (interval: orange; 95 % drop: dashed)")
        ax.set_ylabel("profile log-likelihood - maximum")
    fig.tight_layout()
    return png_bytes(fig)
