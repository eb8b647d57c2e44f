"""The claims of §8.2: rings of arms with no overall model (Figs. 13-16).

A ring run converges when every arm repeats one action and all share it; the ticks are
grouped once per run and agent (:func:`tick_groups`) and read as action codes
(:func:`ring_codes`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from .. import measures
from ..figures import paper as pf
from .verdicts import FIGURE_DPI, MOST, NOT_REPRODUCED, PARTLY, REPRODUCED, SOME, Claim

__all__ = ["analyse_ring", "tick_groups", "ring_codes"]

#: Ticks over which an arm must repeat its cycle to count as periodic (one pattern's length).
WINDOW = 72


def tick_groups(ticks: pd.DataFrame) -> dict[tuple[int, str], pd.DataFrame]:
    """``{(run_id, agent): its rows of ticks.csv in tick order}``, grouped once."""
    return {
        (int(run), agent): rows.sort_values("tick", kind="stable")
        for (run, agent), rows in ticks.groupby(["run_id", "agent"], sort=False)
    }


def ring_codes(groups: dict, run: int, agents: list[str]) -> np.ndarray:
    """``(ticks, agents)`` action codes of one ring run (``groups``: :func:`tick_groups`)."""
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
    claim = _ring_claim(key, title)
    runs = runs.sort_values("run_id")
    conv = runs.converged_tick.to_numpy(float)
    converged = ~np.isnan(conv) & (runs.traditions.to_numpy(float) == 1)
    behaviours, periodic = _ring_runs(runs, ticks, agents)
    labels = {}
    for k, ok in zip(behaviours, converged, strict=True):
        if ok:
            labels[k] = labels.get(k, 0) + 1
    lengths0 = pf.parse_vector(ex[ex.agent == agents[0]].lengths.iloc[0])
    n_zero = labels.get(measures.cyclic_key(np.zeros((WINDOW, len(lengths0)), dtype=int)), 0)
    periodic_ok = np.array([p is not None for p in periodic])
    claim.measured += [
        f"- seeds: {len(runs)}; {int(ticks[ticks.run_id == runs.run_id.iloc[0]].tick.max()) + 1}"
        " ticks per run",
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
    _ring_differences(claim, int((~converged & periodic_ok).sum()), n, n_zero)
    order = [int(r) for r, ok in zip(runs.run_id, converged, strict=True) if ok]
    order += [int(r) for r in runs.run_id if int(r) not in order]
    name = key.replace(".", "_")
    claim.figures += [
        _ring_figure(tables, run, f"{name}_{k}.png", paper_figs, fig_dir)
        for k, run in enumerate(order[:n_figures])
    ]
    return claim


def _ring_claim(key: str, title: str) -> Claim:
    """What §8.2 claims of rings, and how the claim is checked."""
    return Claim(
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


def _ring_runs(runs: pd.DataFrame, ticks: pd.DataFrame, agents: list[str]) -> tuple[list, list]:
    """``(behaviours, periodic)`` per run: the first arm's last behaviour (a cyclic key).

    ``periodic``: the tick from which every arm repeats a cycle of period up to the ring's
    size (``None``: never).
    """
    behaviours, periodic = [], []
    groups = tick_groups(ticks)
    for run in runs.run_id:
        codes = ring_codes(groups, int(run), agents)
        periodic.append(measures.converged_tick(codes, max_period=len(agents), window=WINDOW))
        r = groups[int(run), agents[0]]
        acts = pf.parse_vectors(r[r.exposure == r.exposure.max()].action)
        behaviours.append(measures.cyclic_key(acts.astype(int)))
    return behaviours, periodic


def _ring_differences(claim: Claim, unconverged: int, n: int, n_zero: int) -> None:
    """What differs from the paper: stable cycles instead of one action, the zero action."""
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


def _ring_figure(tables: dict, run: int, name: str, paper_figs: str, fig_dir: Path) -> tuple:
    """The ring of one run in its last exposure, saved as ``name``: ``(name, caption)``."""
    ex, ticks = tables["exposures"], tables["ticks"]
    graph = pf.observation_graph(ex, run)
    fig = pf.population_figure(
        ticks,
        ex,
        graph,
        run_id=run,
        layout="ring",
        title=f"{paper_figs} (run {run}): last exposure",
    )
    fig.savefig(fig_dir / name, dpi=FIGURE_DPI)
    return (
        name,
        f"{paper_figs}: each arm's trace in the last exposure "
        f"(run {run}); arrows from model to imitator",
    )
