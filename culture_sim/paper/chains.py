"""The claims of §8.1: chains of three arms of different embodiments (Figs. 10-12).

Each reads the last arms' demonstration exposures (the behaviour they learned) and the joints
they move (from ``ticks.csv``), and draws the chain's arms after learning.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from .. import measures
from ..figures import paper as pf
from .verdicts import (
    FIGURE_DPI,
    MOST,
    NOT_REPRODUCED,
    PARTLY,
    REPRODUCED,
    SOME,
    Claim,
    listed,
    share_rule,
)

__all__ = ["analyse_chain_fig10", "analyse_chain_fig11", "analyse_chain_fig12", "SAME_SHAPE"]

#: "The same drawing" for traces of different arms (measures.TRADITION_THRESHOLD).
SAME_SHAPE = measures.TRADITION_THRESHOLD


def _chain_rows(tables: dict, agent: str) -> pd.DataFrame:
    """Each run's last recorded exposure of ``agent`` (its demonstration exposure)."""
    ex = tables["exposures"]
    rows = ex[ex.agent == agent]
    return rows[rows.exposure == rows.exposure.max()].sort_values("run_id")


def _dof(tables: dict, agent: str) -> list[int]:
    """Joints in use in each run's last exposure of ``agent`` (from ticks.csv)."""
    t = tables["ticks"]
    rows = t[t.agent == agent]
    last = rows[rows.exposure == rows.exposure.max()]
    out = []
    for _, g in last.groupby("run_id"):
        acts = np.array([pf.parse_vector(a) for a in g.action])
        out.append(measures.dof_in_use(acts))
    return out


def _chain_figure(tables: dict, fig_dir: Path, name: str, title: str) -> tuple[str, str]:
    ex, ticks = tables["exposures"], tables["ticks"]
    run = int(ex.run_id.min())
    graph = pf.observation_graph(ex, run)
    demo = ex[ex.role == "demonstrator"].exposure.max()
    fig = pf.population_figure(
        ticks,
        ex,
        graph,
        run_id=run,
        title=title,
        exposure={
            a: (demo if r == "demonstrator" else None)
            for a, r in ex[ex.run_id == run][["agent", "role"]]
            .drop_duplicates()
            .itertuples(index=False)
        },
    )
    fig.savefig(fig_dir / name, dpi=FIGURE_DPI)
    return name, f"{title}: each arm's behaviour after learning (run 0)"


def analyse_chain_fig10(tables: dict, fig_dir: Path) -> Claim:
    """§8.1 Fig. 10: variation (different actions, similar trace)."""
    last = _chain_rows(tables, "imitator1")
    i0 = _chain_rows(tables, "imitator0")
    ident = last.action_identity_to_origin.to_numpy(float)
    disp = last.shape_disparity_to_origin.to_numpy(float)
    dist = last.distinct_actions.to_numpy(int)
    claim = Claim(
        "8.1-fig10",
        "§8.1 chain 3-DOF -> 2-DOF [30,30] -> 3-DOF, pattern (b) (Fig. 10)",
        "Transmission with variation: the last arm's behaviour looks "
        "qualitatively very similar to the original but is done with different "
        "actions (two of them, as the model's two).",
        "per seed, variation = the last arm's actions differ from the original's "
        "(action identity < 1), it uses 2 distinct actions and its trace has the "
        f"same shape (Procrustes disparity < {SAME_SHAPE}); reproduced when at least "
        f"{MOST:.0%} of the seeds show variation; partly when at least {SOME:.0%} "
        "have different actions with 2 distinct actions (the shape differing); not "
        "reproduced otherwise.",
    )
    variation = (ident < 1) & (dist == 2) & (disp < SAME_SHAPE)
    differ = (ident < 1) & (dist == 2)
    claim.measured += [
        f"- seeds: {len(last)}",
        f"- imitator1 action identity to model0 (last exposure): {listed(ident)}",
        f"- imitator1 distinct actions: {', '.join(map(str, dist))}",
        f"- imitator1 shape disparity to model0: {listed(disp, 3)}",
        f"- imitator0 ([30,30]) action-metric error: {listed(i0.error.to_numpy(float))}; "
        f"shape disparity to model0: {listed(i0.shape_disparity_to_model.to_numpy(float), 3)}",
        f"- variation (all three conditions): {int(variation.sum())}/{len(last)}",
    ]
    claim.verdict = (
        REPRODUCED
        if variation.mean() >= MOST
        else PARTLY
        if differ.mean() >= SOME
        else NOT_REPRODUCED
    )
    if variation.mean() < MOST:
        claim.differences.append(_NO_LOOPS_IN_2_DOF)
    claim.figures.append(
        _chain_figure(tables, fig_dir, "fig10_chain.png", "Fig. 10: 3-2-3 chain, pattern (b)")
    )
    return claim


_NO_LOOPS_IN_2_DOF = (
    "The 2-DOF intermediate cannot draw pattern (b)'s loops: under the joint "
    "correspondence of docs/alice.md §2 (3 vs 2 joints: r = round(1.5) = 2, joint 1 -> "
    "joint 2 and joint 2 -> min(4, 3) = the tip) the action metric compares the "
    "[30,30] arm's elbow with the model's second joint and its tip with the model's "
    "tip, and the best matches of [10,10,0] and [0,10,0] draw a different figure; "
    "the last arm copies that figure, not the original's (several equally good "
    "matches exist, so seeds differ). The paper's Fig. 10 shows a closer likeness."
)
"""The difference of Fig. 10 when the chain does not show variation."""


def analyse_chain_fig11(tables: dict, fig_dir: Path) -> Claim:
    """§8.1 Fig. 11: perfect transmission."""
    last = _chain_rows(tables, "imitator1")
    ident = last.action_identity_to_origin.to_numpy(float)
    dof0 = _dof(tables, "imitator0")
    claim = Claim(
        "8.1-fig11",
        "§8.1 chain 3-DOF -> 6-DOF [10]*6 -> 3-DOF, pattern (a) (Fig. 11)",
        "Perfect transmission: the last arm performs the original "
        "actions exactly; the 6-DOF intermediate freezes alternating joints and uses "
        "three of its six.",
        "per seed, faithful = action identity 1 between the last arm and the "
        f"original; reproduced when at least {MOST:.0%} of the seeds are faithful, "
        f"partly when at least {SOME:.0%}, not reproduced otherwise.",
    )
    faithful = ident >= 1
    claim.measured += [
        f"- seeds: {len(last)}",
        f"- **imitator1 action identity to model0 (last exposure): {listed(ident)}**",
        f"- faithful: {int(faithful.sum())}/{len(last)}",
        f"- joints in use by the 6-DOF imitator0: {', '.join(map(str, dof0))}",
    ]
    claim.verdict = share_rule(float(faithful.mean()))
    if np.median(dof0) != 3:
        claim.differences.append(
            f"Our 6-DOF intermediate moves {np.median(dof0):g} joints (median over seeds), where "
            "the paper's uses three of six. Pattern (a) moves only two of the model's three "
            "joints ([10,0,0], [0,10,0]); with the 3 vs 6 correspondence (model joint i to "
            "imitator joint 2i) two imitator joints are enough to match both actions exactly, "
            "and any extra moving joint is a random proposal that tied (the paper's 'slight "
            "bend' of the last joint is such a case)."
        )
    claim.figures.append(
        _chain_figure(tables, fig_dir, "fig11_chain.png", "Fig. 11: 3-6-3 chain, pattern (a)")
    )
    return claim


def analyse_chain_fig12(tables: dict, fig_dir: Path) -> Claim:
    """§8.1 Fig. 12: simplification; the last arm matches its 3-DOF model closely."""
    last = _chain_rows(tables, "imitator1")
    mid = _chain_rows(tables, "imitator0")
    dof1 = np.array(_dof(tables, "imitator1"))
    disp_m = last.shape_disparity_to_model.to_numpy(float)
    disp_o = last.shape_disparity_to_origin.to_numpy(float)
    dist = last.distinct_actions.to_numpy(int)
    claim = Claim(
        "8.1-fig12",
        "§8.1 chain 6-DOF -> 3-DOF -> 6-DOF on [10,-10,0,-10,-10,0]^36 (Fig. 12)",
        "Simplification: the 3-DOF intermediate cannot match the "
        "pattern faithfully and simplifies it; the last 6-DOF arm matches its 3-DOF "
        "model closely, using three of its six joints and a single action.",
        "per seed, simplified and matched = the last arm's trace has the shape of its "
        f"3-DOF model's (disparity < {SAME_SHAPE}), it uses one distinct action and "
        "at most 3 joints; reproduced when at least "
        f"{MOST:.0%} of the seeds do; partly when at least {SOME:.0%} match the shape "
        "of their model; not reproduced otherwise.",
    )
    dof0 = np.array(_dof(tables, "imitator0"))
    matched = disp_m < SAME_SHAPE
    full = matched & (dist == 1) & (dof1 <= 3)
    claim.measured += [
        f"- seeds: {len(last)}",
        f"- imitator0 (3-DOF) action-metric error against the 6-DOF model: "
        f"{listed(mid.error.to_numpy(float))}; its shape disparity to model0 "
        f"{listed(mid.shape_disparity_to_model.to_numpy(float), 3)}",
        f"- joints in use by imitator0 (3-DOF): {', '.join(map(str, dof0))}; its distinct "
        f"actions: {', '.join(map(str, mid.distinct_actions.astype(int)))}",
        f"- imitator1 shape disparity to its model imitator0: {listed(disp_m, 3)}; to model0: "
        f"{listed(disp_o, 3)}",
        f"- imitator1 action-metric error: {listed(last.error.to_numpy(float))}",
        f"- imitator1 distinct actions: {', '.join(map(str, dist))}; joints in use: "
        f"{', '.join(map(str, dof1))}",
        f"- simplified and matched: {int(full.sum())}/{len(last)}",
    ]
    claim.verdict = (
        REPRODUCED if full.mean() >= MOST else PARTLY if matched.mean() >= SOME else NOT_REPRODUCED
    )
    _fig12_differences(claim, dof0, dof1)
    claim.figures.append(_chain_figure(tables, fig_dir, "fig12_chain.png", "Fig. 12: 6-3-6 chain"))
    return claim


def _fig12_differences(claim: Claim, dof0: np.ndarray, dof1: np.ndarray) -> None:
    """What differs from Fig. 12: a chain that simplifies more, or a last arm moving more."""
    if np.median(dof1) < 3:
        claim.differences.append(
            f"Our chain simplifies more than the paper's: the 3-DOF intermediate moves "
            f"{np.median(dof0):g} joint(s) and the last arm {np.median(dof1):g} (medians), where "
            "the paper's last arm uses three of its six. Under the action metric the 3-DOF arm's "
            "best single action against [10,-10,0,-10,-10,0] (compared at the 6-DOF joints 2, 4 "
            "and 6) need not move all its joints, and the last arm then copies that action."
        )
    if (dof1 > 3).any():
        claim.differences.append(
            "Our last arm moves more than three joints in some seeds: under the action metric "
            "with the 6 vs 3 joint correspondence only joints 2, 4 and 6 are compared, so the "
            "others are free and a random non-zero value there costs nothing as long as it "
            "does not move the compared joints' positions much (the paper notes the same "
            "effect in Fig. 11's 'slight bend')."
        )
