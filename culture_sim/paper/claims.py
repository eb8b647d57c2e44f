"""The paper's claims measured from the tables of ``culture-sim reproduce``, with their verdicts.

Each ``analyse_*`` function reads one experiment's tables (:func:`.paper_figures.read_tables`),
measures its claim of docs/alice.md §9, decides the verdict by the rule printed with it and
draws the paper's figure; :func:`analyse` picks the function of an experiment. The studies
beyond the paper have a report section each (:data:`STUDY_SECTIONS`). They run in the worker
processes of :func:`culture_sim.reproduce.reproduce`, which imports this module only there
(numpy, pandas and matplotlib are not needed to start the runs).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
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
    STUDIES,
    Claim,
    share_rule,
)

#: "The same drawing" for traces of different arms (measures.TRADITION_THRESHOLD).
SAME_SHAPE = measures.TRADITION_THRESHOLD
#: "Close to the original figure" for the correspondence study (Procrustes disparity).
CLOSE_SHAPE = 0.2


def _fmt(values, digits: int = 2) -> str:
    return ", ".join(
        "-" if v is None or (isinstance(v, float) and np.isnan(v)) else f"{v:.{digits}f}"
        for v in values
    )


def _slope(y: np.ndarray) -> float:
    """Least-squares slope of ``y`` against 1, 2, ... (per exposure)."""
    x = np.arange(1, len(y) + 1, dtype=float)
    return float(np.polyfit(x, np.asarray(y, dtype=float), 1)[0])


# --- analyses --------------------------------------------------------------------------------
def _comparison(
    key: str,
    title: str,
    tables: dict,
    a: str,
    b: str,
    la: str,
    lb: str,
    paper: str,
    fig_dir: Path,
    fig_name: str,
) -> tuple[Claim, np.ndarray, np.ndarray, np.ndarray]:
    ex = tables["exposures"]
    A, B = pf.condition_matrix(ex, a), pf.condition_matrix(ex, b)
    ratio = np.nanmean(A, axis=0) / np.nanmean(B, axis=0)
    claim = Claim(key, title, paper, "")
    claim.measured += [
        f"- runs: {A.shape[0]}, exposures: {A.shape[1]}",
        f"- mean error, {la}: {_fmt(np.nanmean(A, axis=0))}",
        f"- mean error, {lb}: {_fmt(np.nanmean(B, axis=0))}",
        f"- **ratio {la} / {lb} per exposure: {_fmt(ratio)}** "
        f"(least-squares slope {_slope(ratio):+.3f} per exposure; it rises between "
        f"{int(np.sum(np.diff(ratio) > 0))} of the {len(ratio) - 1} pairs of consecutive "
        "exposures)",
        f"- runs in which {la} has the lower mean error over all exposures: "
        f"{int(np.sum(np.nanmean(A, axis=1) < np.nanmean(B, axis=1)))}/{A.shape[0]}",
    ]
    keys = [
        ex[(ex.agent == g) & (ex.exposure == ex.exposure.max())].library_keys.mean() for g in (a, b)
    ]
    claim.measured.append(
        f"- library keys after the last exposure (mean): {la} {keys[0]:.0f}, {lb} {keys[1]:.0f}"
    )
    fig = pf.comparison_figure(ex, a, b, label_a=la, label_b=lb, title=title)
    fig.savefig(fig_dir / fig_name, dpi=FIGURE_DPI)
    claim.figures.append((fig_name, f"{title}: {la} (top), {lb} (middle), ratio (bottom)"))
    return claim, A, B, ratio


def analyse_fig4(tables: dict, fig_dir: Path) -> Claim:
    """Fig. 4 has no claim to check: draw the behaviours and check they return home."""
    ex, ticks = tables["exposures"], tables["ticks"]
    claim = Claim(
        "6.1",
        "§6.1 Fig. 4: the model behaviours",
        "Four 72-action behaviours of a "
        "[20,20,20] arm, each returning the arm to its initial position.",
        "reproduced when every pattern has 72 actions and ends outstretched.",
    )
    ok = []
    for agent in dict.fromkeys(ex.agent):
        rows = ticks[(ticks.agent == agent)].sort_values("tick")
        home = bool(np.all(pf.parse_vector(rows.iloc[-1]["state"]) == 0))
        ok.append(len(rows) == 72 and home)
        claim.measured.append(
            f"- ({agent}): {len(rows)} actions, "
            f"{int(ex[ex.agent == agent].distinct_actions.iloc[0])} distinct, "
            f"ends outstretched: {home}"
        )
    claim.verdict = REPRODUCED if all(ok) else NOT_REPRODUCED
    fig = pf.behaviour_figure(ticks, ex)
    fig.savefig(fig_dir / "fig4.png", dpi=FIGURE_DPI)
    claim.figures.append(("fig4.png", "Fig. 4: patterns (a)-(d) on [20,20,20]"))
    return claim


def rule_7_1(A: np.ndarray, B: np.ndarray) -> str:
    """§7.1 (and the ratio part of §7.2): ratio of means below 1 everywhere, trending down."""
    ratio = np.nanmean(A, axis=0) / np.nanmean(B, axis=0)
    below, down = bool(np.all(ratio < 1)), _slope(ratio) < 0
    return REPRODUCED if below and down else PARTLY if below or down else NOT_REPRODUCED


def rule_7_2(A: np.ndarray, B: np.ndarray) -> str:
    """§7.2: the ratio rule of §7.1 and the non-synchronised imitator 'lost'."""
    ratio = np.nanmean(A, axis=0) / np.nanmean(B, axis=0)
    b0, b1, a1 = np.nanmean(B[:, 0]), np.nanmean(B[:, -1]), np.nanmean(A[:, -1])
    n = bool(np.all(ratio < 1)) + (_slope(ratio) < 0) + bool(b1 / b0 > 0.5 and b1 > 2 * a1)
    return REPRODUCED if n == 3 else PARTLY if n else NOT_REPRODUCED


def rule_7_3(A: np.ndarray, B: np.ndarray) -> str:
    """§7.3: ratio above 1 at each exposure of the first half (partly: on average)."""
    ratio = np.nanmean(A, axis=0) / np.nanmean(B, axis=0)
    early = ratio[: max(1, len(ratio) // 2)]
    return REPRODUCED if np.all(early > 1) else PARTLY if np.mean(early) > 1 else NOT_REPRODUCED


def _seed_check(claim: Claim, others: Sequence[dict], a: str, b: str, rule: Callable) -> None:
    """Apply the claim's rule to the reruns under other master seeds; report the verdicts."""
    if not others:
        return
    parts = []
    for seed, tables in others:
        A, B = (pf.condition_matrix(tables["exposures"], g) for g in (a, b))
        ratio = np.nanmean(A, axis=0) / np.nanmean(B, axis=0)
        parts.append(f"seed {seed}: {rule(A, B)} (ratio {_fmt(ratio)})")
    claim.measured.append("- the same rule on reruns under other master seeds: " + "; ".join(parts))


def analyse_s7_1(tables: dict, fig_dir: Path, others: Sequence = ()) -> Claim:
    """§7.1: loose / exact stays below 1 and trends down."""
    claim, A, B, ratio = _comparison(
        "7.1",
        "§7.1 loose vs exact perceptual matching",
        tables,
        "loose",
        "exact",
        "loose",
        "exact",
        "Loose (10 %) matching's mean error falls faster than exact "
        "matching's; exact stays relatively constant; the ratio loose/exact decreases "
        "constantly and stays below 1.",
        fig_dir,
        "fig5_loose.png",
    )
    claim.rule = (
        "reproduced when the ratio is below 1 at every exposure and its "
        "least-squares slope is negative; partly when only one of the two holds; "
        "not reproduced otherwise."
    )
    down = _slope(ratio) < 0
    claim.verdict = rule_7_1(A, B)
    _seed_check(claim, others, "loose", "exact", rule_7_1)
    b0, b1 = np.nanmean(B[:, 0]), np.nanmean(B[:, -1])
    claim.measured.append(
        f"- exact matching's mean error from the first to the last exposure: "
        f"{b0:.2f} -> {b1:.2f} (x{b1 / b0:.2f})"
    )
    if b1 / b0 < 0.5:
        claim.differences.append(
            f"Our exact-matching imitator also learns (its error falls to x{b1 / b0:.2f} of "
            "the first exposure's), where the paper's 'remains relatively constant'. With "
            "synchronisation the model passes through the same 72 (action, state) percepts in "
            "every exposure, so each exact key is revisited once per exposure and improves; "
            "docs/alice.md §4's exact match on the state after the action gives at most 72 keys "
            "for pattern (c)."
        )
    if not down:
        claim.differences.append(
            "The ratio does not trend down over the ten exposures: both imitators improve, "
            "the exact one mostly in its first exposures (see above), so the ratio does not "
            "fall steadily as in Fig. 5."
        )
    return claim


def analyse_s7_2(tables: dict, fig_dir: Path, others: Sequence = ()) -> Claim:
    """§7.2: sync / none below 1 and down; the non-synchronised imitator gets lost."""
    claim, A, B, ratio = _comparison(
        "7.2",
        "§7.2 synchronisation vs none",
        tables,
        "sync",
        "nosync",
        "sync",
        "no sync",
        "The synchronising imitator's error falls very quickly; the non-synchronising one's "
        "stays constant (it gets 'lost'); the ratio decreases constantly and stays below 1.",
        fig_dir,
        "fig6_sync.png",
    )
    b0, b1, a1 = np.nanmean(B[:, 0]), np.nanmean(B[:, -1]), np.nanmean(A[:, -1])
    lost = b1 / b0 > 0.5 and b1 > 2 * a1
    ex = tables["exposures"]
    end = ex[ex.exposure == ex.exposure.max()]
    comp = {
        g: (end[end.agent == g].error_action.mean(), end[end.agent == g].error_state.mean())
        for g in ("sync", "nosync")
    }
    claim.rule = (
        "ratio rule as for §7.1; the non-synchronised imitator is 'lost' when its "
        "last mean error is more than half its first and more than twice the "
        "synchronised one's last. reproduced when the ratio rule holds in full and "
        "it is lost; partly when some of these hold; not reproduced when none does."
    )
    below = bool(np.all(ratio < 1))
    claim.verdict = rule_7_2(A, B)
    _seed_check(claim, others, "sync", "nosync", rule_7_2)
    claim.measured.append(
        f"- no-sync mean error first -> last exposure: {b0:.2f} -> {b1:.2f}; "
        f"sync last: {a1:.2f}; lost: {lost}"
    )
    if not below:
        claim.differences.append(
            f"The ratio is {ratio[0]:.2f} at the first exposure: there both imitators start "
            "outstretched with an empty library (synchronisation only acts from the second "
            "exposure on), so the first exposure cannot differ but by chance."
        )
    if not lost:
        claim.differences.append(
            "Our non-synchronised imitator improves more than the paper's 'lost' one."
        )
    elif b1 / b0 < 0.8:
        claim.differences.append(
            f"Our non-synchronised imitator is behind but not quite 'lost': its error still "
            f"falls to x{b1 / b0:.2f} of its first exposure's, where the paper's stays "
            "constant. Without resets it keeps perceiving the model's keys (the model is "
            "reset every exposure, and with looseness 0.1 on action + state the keys do not "
            "involve the imitator's own pose), so what it learns still applies; only the "
            "state half of its error stays high because its pose drifts: in the last exposure "
            f"action errors sync {comp['sync'][0]:.2f} / no sync {comp['nosync'][0]:.2f}, "
            f"state errors {comp['sync'][1]:.2f} / {comp['nosync'][1]:.2f}."
        )
    return claim


def analyse_s7_3(tables: dict, fig_dir: Path, others: Sequence = ()) -> Claim:
    """§7.3: proprioceptive / none above 1 in the early exposures."""
    claim, A, B, ratio = _comparison(
        "7.3",
        "§7.3 proprioceptive keys vs none",
        tables,
        "proprio",
        "noproprio",
        "proprioception",
        "none",
        "Contrary to the hypothesis, the imitator with proprioceptive "
        "keys learns more slowly: the ratio proprioceptive/none is above 1 and increasing, "
        "only towards the end seeming to decrease.",
        fig_dir,
        "fig7_proprio.png",
    )
    half = max(1, len(ratio) // 2)
    early = ratio[:half]
    claim.rule = (
        f"reproduced when the ratio is above 1 at each of the first {half} "
        "exposures; partly when their mean is above 1; not reproduced otherwise. "
        "The trend (increasing) is reported, not judged."
    )
    claim.verdict = rule_7_3(A, B)
    _seed_check(claim, others, "proprio", "noproprio", rule_7_3)
    claim.measured.append(
        f"- ratio over the first {half} exposures: {_fmt(early)}; slope over "
        f"all exposures {_slope(ratio):+.3f}; maximum at exposure "
        f"{int(np.nanargmax(ratio)) + 1}"
    )
    if _slope(ratio) > 0 and int(np.nanargmax(ratio)) == len(ratio) - 1:
        claim.differences.append(
            "Our ratio keeps increasing to the last exposure; the paper's "
            "seems to decrease towards the end."
        )
    return claim


def _first_perfect(identity: np.ndarray) -> int | None:
    """First exposure (0-based) from which identity stays 1 to the end."""
    ok = identity >= 1.0
    if not ok[-1]:
        return None
    k = len(ok)
    while k > 0 and ok[k - 1]:
        k -= 1
    return k


def analyse_s7_4_growth(tables: dict, fig_dir: Path) -> Claim:
    """§7.4 growth: the growing imitator reaches a perfect imitation of pattern (d)."""
    ex, ticks = tables["exposures"], tables["ticks"]
    im = ex[ex.agent == "imitator0"]
    ident = pf.condition_matrix(ex, "imitator0", "action_identity_to_model")
    err = pf.condition_matrix(ex, "imitator0", "error")
    claim = Claim(
        "7.4-growth",
        "§7.4 learning while growing (Fig. 8)",
        "An imitator growing from [10,10,10] to [20,20,20] (+1 every two exposures) "
        "while learning pattern (d) with the action metric achieves a perfect "
        "imitation of the model behaviour.",
        "per seed, perfect = the imitator performs the model's actions (action "
        "identity 1) in the last exposure, at [20,20,20], with error 0; reproduced "
        f"when at least {MOST:.0%} of the seeds are perfect, partly when at least "
        f"{SOME:.0%}, else not reproduced.",
    )
    firsts = [_first_perfect(r) for r in ident]
    perfect = (ident[:, -1] >= 1) & (np.abs(err[:, -1]) < 1e-9)
    last_len = im[im.exposure == im.exposure.max()].lengths.iloc[0]
    claim.measured += [
        f"- seeds: {len(ident)}; last exposure {ident.shape[1]} at lengths [{last_len}]",
        f"- perfect at the end: {int(perfect.sum())}/{len(perfect)}",
        "- exposure (1-based) from which the imitator performs exactly the model's actions, per "
        "seed: " + ", ".join("never" if f is None else str(f + 1) for f in firsts),
        "- lengths at that exposure: "
        + ", ".join(
            "-" if f is None else im[(im.run_id == r) & (im.exposure == f)].lengths.iloc[0]
            for r, f in zip(sorted(im.run_id.unique()), firsts, strict=True)
        ),
        f"- mean action-metric error per exposure: {_fmt(np.nanmean(err, axis=0))}",
    ]
    claim.verdict = share_rule(float(perfect.mean()))
    claim.differences.append(
        "The action metric is not normalised for size (docs/alice.md §3), so while the imitator "
        "is smaller than the model its error stays above 0 even when it performs exactly the "
        "model's actions; it reaches 0 only at [20,20,20]. The rule +1 every 2 exposures makes "
        "the arm [20,20,20] from exposure 21 (1-based), so we run 21 exposures where the paper "
        "shows 20."
    )
    fig = pf.development_grid(
        ticks, ex, "imitator0", ncols=7, title="Fig. 8 (run 0): growing imitator, pattern (d)"
    )
    fig.savefig(fig_dir / "fig8_growth.png", dpi=FIGURE_DPI)
    claim.figures.append(
        (
            "fig8_growth.png",
            "Fig. 8: the imitator's trace after each exposure "
            "(three previous ones fading), lengths in the titles",
        )
    )
    return claim


def analyse_s7_4_shrink(tables: dict, fig_dir: Path) -> Claim:
    """§7.4 shrink and regrow: the imitator recovers."""
    ex, ticks = tables["exposures"], tables["ticks"]
    ident = pf.condition_matrix(ex, "imitator0", "action_identity_to_model")
    err = pf.condition_matrix(ex, "imitator0", "error")
    im = ex[(ex.agent == "imitator0") & (ex.run_id == ex.run_id.min())].sort_values("exposure")
    sizes = np.array([pf.parse_vector(v)[0] for v in im.lengths])
    changing = np.flatnonzero(sizes < sizes[0])
    lo, hi = (int(changing[0]), int(changing[-1])) if len(changing) else (0, 0)
    claim = Claim(
        "7.4-shrink",
        "§7.4 shrinking and regrowing after learning (Fig. 9)",
        "After 20 exposures at [20,20,20] (pattern (c), action metric) the imitator "
        "shrinks by one unit per exposure to [10,10,10] and grows back; at small sizes "
        "the (unnormalised) action metric does not distinguish well between actions, "
        "but the imitator recovers when it grows back.",
        "per seed, recovered = action identity 1 in the last exposure (at "
        "[20,20,20]); degraded = identity below 1 in some exposure while it is "
        f"smaller. reproduced when at least {MOST:.0%} of the seeds recover and at "
        "least one degraded first (there was something to recover from); partly when "
        f"at least {MOST:.0%} recover but none degraded; not reproduced otherwise.",
    )
    before = ident[:, lo - 1]
    during = ident[:, lo : hi + 1].min(axis=1)
    end = ident[:, -1]
    recovered, degraded = end >= 1, during < 1
    claim.measured += [
        f"- seeds: {len(ident)}; smaller than [20,20,20] in exposures {lo + 1}-{hi + 1}",
        f"- action identity before shrinking (exposure {lo}): {_fmt(before)}",
        f"- lowest action identity while smaller: {_fmt(during)}",
        f"- action identity in the last exposure: {_fmt(end)}",
        "- mean action-metric error at [20,20,20] before shrinking "
        f"{np.nanmean(err[:, lo - 1]):.2f}, at [10,10,10] "
        f"{np.nanmean(err[:, int(np.argmin(sizes))]):.2f}, at the end "
        f"{np.nanmean(err[:, -1]):.2f}",
    ]
    if recovered.mean() >= MOST:
        claim.verdict = REPRODUCED if degraded.any() else PARTLY
    else:
        claim.verdict = NOT_REPRODUCED
    if not degraded.any():
        claim.differences.append(
            "Our imitator never loses the model's actions while it shrinks: the library entry "
            "is found by the model's action (its key does not depend on the imitator's "
            "lengths), and under the action metric the stored action stays the best candidate "
            "at every size from [19,19,19] to [10,10,10], so no random proposal replaces it. "
            "Only the error grows, because the metric is not normalised for size. There is "
            "nothing to recover from; the paper's remark that the metric 'does not distinguish "
            "well' at small sizes suggests its imitator did lose some actions."
        )
    shown = list(range(max(0, lo - 2), ident.shape[1]))
    fig = pf.development_grid(
        ticks,
        ex,
        "imitator0",
        exposures_shown=shown,
        ncols=7,
        title="Fig. 9 (run 0): shrinking and regrowing, pattern (c)",
    )
    fig.savefig(fig_dir / "fig9_shrink.png", dpi=FIGURE_DPI)
    claim.figures.append(
        ("fig9_shrink.png", "Fig. 9: the imitator's trace per exposure from just before it shrinks")
    )
    return claim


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
        f"- imitator1 action identity to model0 (last exposure): {_fmt(ident)}",
        f"- imitator1 distinct actions: {', '.join(map(str, dist))}",
        f"- imitator1 shape disparity to model0: {_fmt(disp, 3)}",
        f"- imitator0 ([30,30]) action-metric error: {_fmt(i0.error.to_numpy(float))}; "
        f"shape disparity to model0: {_fmt(i0.shape_disparity_to_model.to_numpy(float), 3)}",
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
        claim.differences.append(
            "The 2-DOF intermediate cannot draw pattern (b)'s loops: under the joint "
            "correspondence of docs/alice.md §2 (3 vs 2 joints: r = round(1.5) = 2, joint 1 -> "
            "joint 2 and joint 2 -> min(4, 3) = the tip) the action metric compares the "
            "[30,30] arm's elbow with the model's second joint and its tip with the model's "
            "tip, and the best matches of [10,10,0] and [0,10,0] draw a different figure; "
            "the last arm copies that figure, not the original's (several equally good "
            "matches exist, so seeds differ). The paper's Fig. 10 shows a closer likeness."
        )
    claim.figures.append(
        _chain_figure(tables, fig_dir, "fig10_chain.png", "Fig. 10: 3-2-3 chain, pattern (b)")
    )
    return claim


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
        f"- **imitator1 action identity to model0 (last exposure): {_fmt(ident)}**",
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
        f"{_fmt(mid.error.to_numpy(float))}; its shape disparity to model0 "
        f"{_fmt(mid.shape_disparity_to_model.to_numpy(float), 3)}",
        f"- joints in use by imitator0 (3-DOF): {', '.join(map(str, dof0))}; its distinct "
        f"actions: {', '.join(map(str, mid.distinct_actions.astype(int)))}",
        f"- imitator1 shape disparity to its model imitator0: {_fmt(disp_m, 3)}; to model0: "
        f"{_fmt(disp_o, 3)}",
        f"- imitator1 action-metric error: {_fmt(last.error.to_numpy(float))}",
        f"- imitator1 distinct actions: {', '.join(map(str, dist))}; joints in use: "
        f"{', '.join(map(str, dof1))}",
        f"- simplified and matched: {int(full.sum())}/{len(last)}",
    ]
    claim.verdict = (
        REPRODUCED if full.mean() >= MOST else PARTLY if matched.mean() >= SOME else NOT_REPRODUCED
    )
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
    claim.figures.append(_chain_figure(tables, fig_dir, "fig12_chain.png", "Fig. 12: 6-3-6 chain"))
    return claim


def _tick_groups(ticks: pd.DataFrame) -> dict[tuple[int, str], pd.DataFrame]:
    """``{(run_id, agent): its rows of ticks.csv in tick order}``, grouped once."""
    return {
        (int(run), agent): rows.sort_values("tick", kind="stable")
        for (run, agent), rows in ticks.groupby(["run_id", "agent"], sort=False)
    }


def _ring_codes(groups: dict, run: int, agents: list[str]) -> np.ndarray:
    """``(ticks, agents)`` action codes of one ring run (``groups``: :func:`_tick_groups`)."""
    cols = [
        measures.action_codes(pf.parse_vectors(groups[run, a].action).astype(np.int64))
        for a in agents
    ]
    n = min(len(c) for c in cols)
    return np.stack([c[:n] for c in cols], axis=1)


def analyse_ring(
    key: str, title: str, paper_figs: str, tables: dict, fig_dir: Path, n_figures: int = 1
) -> Claim:
    """§8.2: rings converge to a stable shared behaviour; different runs differ."""
    ex, runs, ticks = tables["exposures"], tables["runs"], tables["ticks"]
    agents = list(dict.fromkeys(ex.agent))
    n = len(agents)
    T = 72
    claim = Claim(
        key,
        title,
        "With no overall model and the action metric, the arms of the "
        "ring come to imitate each other and a stable behaviour emerges and is shared "
        "(the arms settle into repeating a single action); different runs yield "
        "different emergent behaviours.",
        "per seed, converged = every arm repeats one action for at least 72 ticks "
        "(runs.csv converged_tick) and all arms share it (one tradition); reproduced "
        f"when at least {MOST:.0%} of the seeds converge and the converged runs "
        f"show at least two different behaviours; partly when at least {SOME:.0%} "
        "converge, or when most settle into a stable behaviour with a period up to "
        "the ring's size; not reproduced otherwise.",
    )
    runs = runs.sort_values("run_id")
    conv = runs.converged_tick.to_numpy(float)
    shared = runs.traditions.to_numpy(float) == 1
    converged = ~np.isnan(conv) & shared
    behaviours, periodic = [], []
    first = agents[0]
    lengths0 = pf.parse_vector(ex[ex.agent == first].lengths.iloc[0])
    groups = _tick_groups(ticks)
    for run in runs.run_id:
        codes = _ring_codes(groups, int(run), agents)
        periodic.append(measures.converged_tick(codes, max_period=n, window=T))
        r = groups[int(run), first]
        acts = pf.parse_vectors(r[r.exposure == r.exposure.max()].action)
        behaviours.append(measures.cyclic_key(acts.astype(int)))
    labels = {}
    for k, ok in zip(behaviours, converged, strict=True):
        if ok:
            labels[k] = labels.get(k, 0) + 1
    zero = measures.cyclic_key(np.zeros((T, len(lengths0)), dtype=int))
    n_zero = labels.get(zero, 0)
    periodic_ok = np.array([p is not None for p in periodic])
    ticks_total = int(ticks[ticks.run_id == runs.run_id.iloc[0]].tick.max()) + 1
    claim.measured += [
        f"- seeds: {len(runs)}; {ticks_total} ticks per run",
        "- **converged tick (every arm repeating one action for 72 ticks), per seed: "
        + ", ".join("never" if np.isnan(c) else str(int(c)) for c in conv)
        + "**",
        f"- converged and shared: {int(converged.sum())}/{len(runs)}; median converged tick "
        + (f"{np.median(conv[converged]):.0f}" if converged.any() else "-"),
        f"- stable with a period up to {n} ticks (every arm), first tick per seed: "
        + ", ".join("never" if p is None else str(p) for p in periodic),
        f"- traditions in the last exposure, per seed: "
        f"{', '.join(str(int(x)) for x in runs.traditions)}",
        f"- different emergent behaviours among the converged runs: {len(labels)}"
        + (f" ({n_zero} of the converged runs settled on the zero action)" if n_zero else ""),
    ]
    share = float(converged.mean())
    if share >= MOST and len(labels) >= 2:
        claim.verdict = REPRODUCED
    elif share >= SOME or periodic_ok.mean() >= MOST:
        claim.verdict = PARTLY
    else:
        claim.verdict = NOT_REPRODUCED
    unconverged = int((~converged & periodic_ok).sum())
    if unconverged:
        claim.differences.append(
            f"{unconverged} run(s) settled instead into a stable cycle of several actions "
            f"(period up to {n}) travelling round the ring: each arm copies its neighbour "
            "exactly (error 0), one tick late (docs/alice.md §7: an arm perceives what its model "
            "did on the previous tick), so a sequence of up to n different actions circulates "
            "forever. Exact copies are absorbing (a library action with error 0 wins every "
            "tie), so these runs never reach the single repeated action the paper reports."
        )
    if n_zero:
        claim.differences.append(
            f"{n_zero} converged run(s) share the zero action (all arms still), a trivial "
            "tradition the paper mentions only for effect metrics."
        )
    order = [int(r) for r, ok in zip(runs.run_id, converged, strict=True) if ok]
    order += [int(r) for r in runs.run_id if int(r) not in order]
    for k, run in enumerate(order[:n_figures]):
        graph = pf.observation_graph(ex, run)
        name = f"{key.replace('.', '_')}_{k}.png"
        fig = pf.population_figure(
            ticks,
            ex,
            graph,
            run_id=run,
            layout="ring",
            title=f"{paper_figs} (run {run}): last exposure",
        )
        fig.savefig(fig_dir / name, dpi=FIGURE_DPI)
        claim.figures.append(
            (
                name,
                f"{paper_figs}: each arm's trace in the last exposure "
                f"(run {run}); arrows from model to imitator",
            )
        )
    return claim


def analyse(key: str, tables: dict, fig_dir: Path, others: Sequence = ()) -> Claim:
    """The claim of experiment ``key`` measured from its tables.

    ``others``: ``(master seed, tables)`` of reruns under other master seeds (§7.1-7.3).
    """
    if key == "fig4":
        return analyse_fig4(tables, fig_dir)
    checked = {"s7_1": analyse_s7_1, "s7_2": analyse_s7_2, "s7_3": analyse_s7_3}
    if key in checked:
        return checked[key](tables, fig_dir, others)
    simple = {
        "s7_4_growth": analyse_s7_4_growth,
        "s7_4_shrink": analyse_s7_4_shrink,
        "s8_1_fig10": analyse_chain_fig10,
        "s8_1_fig11": analyse_chain_fig11,
        "s8_1_fig12": analyse_chain_fig12,
    }
    if key in simple:
        return simple[key](tables, fig_dir)
    rings = {
        "s8_2_ring6": ("8.2-ring6", "§8.2 ring of six [15,15,15,15] arms", "Fig. 13", 1),
        "s8_2_ring6_mixed": (
            "8.2-ring6-mixed",
            "§8.2 ring of six arms alternating [20,20,20] and [10,10,10,10,10]",
            "Fig. 14",
            1,
        ),
        "s8_2_ring3": ("8.2-ring3", "§8.2 ring of three [15,15,15,15] arms", "Figs. 15-16", 2),
    }
    k, title, figs, nf = rings[key]
    return analyse_ring(k, title, figs, tables, fig_dir, nf)


# --- studies beyond the paper ---------------------------------------------------------------
def analyse_fig10_correspondence(folder: Path, fig_dir: Path, results: Path) -> list[str]:
    """The report's section on the Fig. 10 chain under each correspondence mapping.

    Each arm's demonstration exposure (its learned behaviour) against the original model0,
    per mapping: the table, the closest mapping by an explicit rule, and a figure.
    """
    from ..figures.results import load_results
    from ..figures.study import imitator_exposures

    last = imitator_exposures(load_results(folder), last=True)
    points = list(dict.fromkeys(last["point"]))

    def mapping(point: str) -> str:  # the label names the swept key: "correspondence=clamp"
        return point.split("=", 1)[-1]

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
            f"| `{mapping(p)}` | {i0['shape_disparity_to_origin'].mean():.3f} "
            f"| {i0['error'].mean():.2f} "
            f"| {np.mean(disp):.3f} ({np.min(disp):.3f}) "
            f"| {i1['trace_distance_to_origin'].mean():.1f} | {np.mean(ident):.2f} "
            f"| {np.mean(dist):.1f} | {close}/{len(i1)} | {variation}/{len(i1)} |"
        )
    closest = min(points, key=lambda p: score[p][:2])
    steadiest = min(points, key=lambda p: score[p][2])
    runs = len(last[last["agent"] == "imitator1"])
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
        f"`{mapping(closest)}` ({score[closest][0]:.3f}, "
        f"{-score[closest][1]}/{runs // len(points)} "
        f"seeds below {CLOSE_SHAPE}). The most consistent over seeds (least standard "
        f"deviation of that disparity): `{mapping(steadiest)}` "
        f"({score[steadiest][2]:.3f}). Seeds "
        f"showing the paper's variation (a similar figure drawn with different actions): "
        f"{variations} of {runs}"
        + (" - no mapping gives the paper's combination." if variations == 0 else "."),
        "",
        f"![{caption}]({rel}/{name})",
        "",
        f"*{caption}*",
        "",
    ]


#: The report section of each study of :data:`STUDIES`.
STUDY_SECTIONS: dict[str, Callable[[Path, Path, Path], list[str]]] = {
    "fig10_correspondence": analyse_fig10_correspondence,
}
