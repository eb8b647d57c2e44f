"""The claims of §6-§7: one imitator learning from one model (Figs. 4-9).

§6.1 draws the model behaviours; §7.1-§7.3 compare two conditions by the ratio of their mean
errors per exposure (:func:`rule_7_1`, :func:`rule_7_2`, :func:`rule_7_3`, also applied to
reruns under other master seeds); §7.4 follows an imitator that grows, or shrinks and regrows.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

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

__all__ = [
    "analyse_fig4",
    "analyse_s7_1",
    "analyse_s7_2",
    "analyse_s7_3",
    "analyse_s7_4_growth",
    "analyse_s7_4_shrink",
    "rule_7_1",
    "rule_7_2",
    "rule_7_3",
]


def _slope(y: np.ndarray) -> float:
    """Least-squares slope of ``y`` against 1, 2, ... (per exposure)."""
    x = np.arange(1, len(y) + 1, dtype=float)
    return float(np.polyfit(x, np.asarray(y, dtype=float), 1)[0])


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
        f"- mean error, {la}: {listed(np.nanmean(A, axis=0))}",
        f"- mean error, {lb}: {listed(np.nanmean(B, axis=0))}",
        f"- **ratio {la} / {lb} per exposure: {listed(ratio)}** "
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
        parts.append(f"seed {seed}: {rule(A, B)} (ratio {listed(ratio)})")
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
    claim.rule = (
        "ratio rule as for §7.1; the non-synchronised imitator is 'lost' when its "
        "last mean error is more than half its first and more than twice the "
        "synchronised one's last. reproduced when the ratio rule holds in full and "
        "it is lost; partly when some of these hold; not reproduced when none does."
    )
    claim.verdict = rule_7_2(A, B)
    _seed_check(claim, others, "sync", "nosync", rule_7_2)
    claim.measured.append(
        f"- no-sync mean error first -> last exposure: {b0:.2f} -> {b1:.2f}; "
        f"sync last: {a1:.2f}; lost: {lost}"
    )
    _s7_2_differences(claim, tables, ratio, b1 / b0, lost)
    return claim


def _s7_2_differences(claim: Claim, tables: dict, ratio, kept: float, lost: bool) -> None:
    """What differs from §7.2: a first exposure at chance, an imitator not quite lost.

    ``kept``: the non-synchronised imitator's last mean error over its first.
    """
    ex = tables["exposures"]
    end = ex[ex.exposure == ex.exposure.max()]
    comp = {
        g: (end[end.agent == g].error_action.mean(), end[end.agent == g].error_state.mean())
        for g in ("sync", "nosync")
    }
    if not bool(np.all(ratio < 1)):
        claim.differences.append(
            f"The ratio is {ratio[0]:.2f} at the first exposure: there both imitators start "
            "outstretched with an empty library (synchronisation only acts from the second "
            "exposure on), so the first exposure cannot differ but by chance."
        )
    if not lost:
        claim.differences.append(
            "Our non-synchronised imitator improves more than the paper's 'lost' one."
        )
    elif kept < 0.8:
        claim.differences.append(
            f"Our non-synchronised imitator is behind but not quite 'lost': its error still "
            f"falls to x{kept:.2f} of its first exposure's, where the paper's stays "
            "constant. Without resets it keeps perceiving the model's keys (the model is "
            "reset every exposure, and with looseness 0.1 on action + state the keys do not "
            "involve the imitator's own pose), so what it learns still applies; only the "
            "state half of its error stays high because its pose drifts: in the last exposure "
            f"action errors sync {comp['sync'][0]:.2f} / no sync {comp['nosync'][0]:.2f}, "
            f"state errors {comp['sync'][1]:.2f} / {comp['nosync'][1]:.2f}."
        )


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
        f"- ratio over the first {half} exposures: {listed(early)}; slope over "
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
    ex = tables["exposures"]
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
        f"- mean action-metric error per exposure: {listed(np.nanmean(err, axis=0))}",
    ]
    claim.verdict = share_rule(float(perfect.mean()))
    claim.differences.append(
        "The action metric is not normalised for size (docs/alice.md §3), so while the imitator "
        "is smaller than the model its error stays above 0 even when it performs exactly the "
        "model's actions; it reaches 0 only at [20,20,20]. The rule +1 every 2 exposures makes "
        "the arm [20,20,20] from exposure 21 (1-based), so we run 21 exposures where the paper "
        "shows 20."
    )
    claim.figures.append(_growth_figure(tables, fig_dir))
    return claim


def _growth_figure(tables: dict, fig_dir: Path) -> tuple[str, str]:
    """Fig. 8: the imitator's trace after each exposure of run 0."""
    fig = pf.development_grid(
        tables["ticks"],
        tables["exposures"],
        "imitator0",
        ncols=7,
        title="Fig. 8 (run 0): growing imitator, pattern (d)",
    )
    fig.savefig(fig_dir / "fig8_growth.png", dpi=FIGURE_DPI)
    return (
        "fig8_growth.png",
        "Fig. 8: the imitator's trace after each exposure "
        "(three previous ones fading), lengths in the titles",
    )


def analyse_s7_4_shrink(tables: dict, fig_dir: Path) -> Claim:
    """§7.4 shrink and regrow: the imitator recovers."""
    ex = tables["exposures"]
    ident = pf.condition_matrix(ex, "imitator0", "action_identity_to_model")
    err = pf.condition_matrix(ex, "imitator0", "error")
    sizes, lo, hi = _shrinking(ex)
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
        f"- action identity before shrinking (exposure {lo}): {listed(before)}",
        f"- lowest action identity while smaller: {listed(during)}",
        f"- action identity in the last exposure: {listed(end)}",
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
        claim.differences.append(_NOTHING_TO_RECOVER)
    claim.figures.append(_shrink_figure(tables, range(max(0, lo - 2), ident.shape[1]), fig_dir))
    return claim


def _shrinking(ex) -> tuple[np.ndarray, int, int]:
    """``(sizes, lo, hi)``: when run 0's imitator is smaller than at the start.

    ``sizes``: its first segment's length in each exposure; ``lo``, ``hi``: the first and last
    exposures (from 0) in which it is shorter (``0, 0``: none).
    """
    im = ex[(ex.agent == "imitator0") & (ex.run_id == ex.run_id.min())].sort_values("exposure")
    sizes = np.array([pf.parse_vector(v)[0] for v in im.lengths])
    changing = np.flatnonzero(sizes < sizes[0])
    lo, hi = (int(changing[0]), int(changing[-1])) if len(changing) else (0, 0)
    return sizes, lo, hi


_NOTHING_TO_RECOVER = (
    "Our imitator never loses the model's actions while it shrinks: the library entry "
    "is found by the model's action (its key does not depend on the imitator's "
    "lengths), and under the action metric the stored action stays the best candidate "
    "at every size from [19,19,19] to [10,10,10], so no random proposal replaces it. "
    "Only the error grows, because the metric is not normalised for size. There is "
    "nothing to recover from; the paper's remark that the metric 'does not distinguish "
    "well' at small sizes suggests its imitator did lose some actions."
)
"""The difference of §7.4 (shrinking) when no seed's imitator degraded."""


def _shrink_figure(tables: dict, shown, fig_dir: Path) -> tuple[str, str]:
    """Fig. 9: the imitator's trace in each of the exposures ``shown`` of run 0."""
    fig = pf.development_grid(
        tables["ticks"],
        tables["exposures"],
        "imitator0",
        exposures_shown=list(shown),
        ncols=7,
        title="Fig. 9 (run 0): shrinking and regrowing, pattern (c)",
    )
    fig.savefig(fig_dir / "fig9_shrink.png", dpi=FIGURE_DPI)
    return (
        "fig9_shrink.png",
        "Fig. 9: the imitator's trace per exposure from just before it shrinks",
    )
