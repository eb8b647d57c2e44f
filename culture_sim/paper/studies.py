"""The report's sections on the studies beyond the paper (:data:`~.verdicts.STUDIES`).

Each section function reads its study's results folder and returns the section's Markdown lines
(no verdict: these studies have no claim of the paper to check).
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

import numpy as np

from ..figures import paper as pf
from ..figures.results import load_results
from ..figures.study import imitator_exposures
from .chains import SAME_SHAPE
from .verdicts import FIGURE_DPI, STUDIES

__all__ = ["STUDY_SECTIONS", "analyse_fig10_correspondence", "CLOSE_SHAPE"]

#: "Close to the original figure" for the correspondence study (Procrustes disparity).
CLOSE_SHAPE = 0.2


def analyse_fig10_correspondence(folder: Path, fig_dir: Path, results: Path) -> list[str]:
    """The report's section on the Fig. 10 chain under each correspondence mapping.

    Each arm's demonstration exposure (its learned behaviour) against the original model0,
    per mapping: the table, the closest mapping by an explicit rule, and a figure.
    """
    last = imitator_exposures(load_results(folder), last=True)
    points = list(dict.fromkeys(last["point"]))
    table, score, variations = _correspondence_table(last, points)
    closest = min(points, key=lambda p: score[p][:2])
    steadiest = min(points, key=lambda p: score[p][2])
    runs = len(last[last["agent"] == "imitator1"])
    figure = _correspondence_figure(last, fig_dir)
    return [
        f"## {STUDIES[0].title}",
        "",
        "The paper's App. A rule (`clamp`) is one choice among the correspondence mappings of "
        "`alice.correspondence` (docs/alice.md). `scenarios/studies/fig10_correspondence.yaml` "
        "runs the Fig. 10 chain (model0 [20,20,20] on pattern (b) -> imitator0 [30,30] -> "
        "imitator1 [20,20,20], action metric, looseness 0.1, synchronised, generational "
        "protocol) under each named mapping; its seeds differ from the §8.1 runs above, so the "
        f"`clamp` row is a second sample of that experiment. Tables: `{results}/"
        f"{STUDIES[0].key}/`. Each arm's demonstration exposure is compared with the original "
        "model0 (means over the seeds).",
        "",
        *table,
        "",
        "Shape disparity: Procrustes, 0 = the same shape (scale, rotation and reflection "
        "removed), 1 = nothing in common; trace distance in length units; variation = the "
        "§8.1 rule above (action identity < 1, 2 distinct actions, disparity "
        f"< {SAME_SHAPE}). Errors are each mapping's own action-metric error, not comparable "
        "across mappings.",
        "",
        f'**Closest to "qualitatively very similar"** (rule: the lowest mean shape '
        f"disparity of imitator1 to model0, ties broken by more seeds below {CLOSE_SHAPE}): "
        f"`{_mapping(closest)}` ({score[closest][0]:.3f}, "
        f"{-score[closest][1]}/{runs // len(points)} "
        f"seeds below {CLOSE_SHAPE}). The most consistent over seeds (least standard "
        f"deviation of that disparity): `{_mapping(steadiest)}` "
        f"({score[steadiest][2]:.3f}). Seeds "
        f"showing the paper's variation (a similar figure drawn with different actions): "
        f"{variations} of {runs}"
        + (" - no mapping gives the paper's combination." if variations == 0 else "."),
        "",
        *figure,
    ]


def _mapping(point: str) -> str:
    """The mapping of a point: its label names the swept key (``correspondence=clamp``)."""
    return point.split("=", 1)[-1]


def _correspondence_table(last, points: list[str]) -> tuple[list[str], dict, int]:
    """``(table lines, score per point, seeds showing the paper's variation)``.

    ``score``: ``(mean disparity of imitator1, minus its seeds below CLOSE_SHAPE, its sd)``.
    """
    table = [
        "| mapping | imitator0 shape disparity | imitator0 error | imitator1 shape disparity, "
        "mean (min) | imitator1 trace distance | imitator1 action identity | imitator1 distinct "
        f"actions | imitator1 disparity < {CLOSE_SHAPE} | variation (paper's Fig. 10) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    score = {}
    variations = 0
    for p in points:
        i0 = last[(last["point"] == p) & (last["agent"] == "imitator0")]
        i1 = last[(last["point"] == p) & (last["agent"] == "imitator1")]
        disp = i1["shape_disparity_to_origin"].to_numpy(float)
        ident = i1["action_identity_to_origin"].to_numpy(float)
        dist = i1["distinct_actions"].to_numpy(int)
        close = int((disp < CLOSE_SHAPE).sum())
        variation = int(((ident < 1) & (dist == 2) & (disp < SAME_SHAPE)).sum())
        variations += variation
        score[p] = (float(np.mean(disp)), -close, float(np.std(disp)))
        table.append(
            f"| `{_mapping(p)}` | {i0['shape_disparity_to_origin'].mean():.3f} "
            f"| {i0['error'].mean():.2f} "
            f"| {np.mean(disp):.3f} ({np.min(disp):.3f}) "
            f"| {i1['trace_distance_to_origin'].mean():.1f} | {np.mean(ident):.2f} "
            f"| {np.mean(dist):.1f} | {close}/{len(i1)} | {variation}/{len(i1)} |"
        )
    return table, score, variations


def _correspondence_figure(last, fig_dir: Path) -> list[str]:
    """The section's figure, saved under ``fig_dir``: its Markdown lines."""
    name = "fig10_correspondence.png"
    fig = pf.points_figure(
        last,
        ["imitator0", "imitator1"],
        "shape_disparity_to_origin",
        label="shape disparity to model0",
        title="Fig. 10 chain under each correspondence: the learned behaviours against model0",
        line=SAME_SHAPE,
    )
    fig.savefig(fig_dir / name, dpi=FIGURE_DPI)
    rel = os.path.relpath(fig_dir, fig_dir.parent)
    caption = (
        "Shape disparity (Procrustes) of each arm's learned behaviour to the original model0, "
        "by mapping: one dot per seed, bars the means; dotted: the same-shape level"
    )
    return [f"![{caption}]({rel}/{name})", "", f"*{caption}*", ""]


#: The report section of each study of :data:`STUDIES`.
STUDY_SECTIONS: dict[str, Callable[[Path, Path, Path], list[str]]] = {
    "fig10_correspondence": analyse_fig10_correspondence,
}
