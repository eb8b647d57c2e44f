"""What the model's Mesa ``DataCollector`` records, once per exposure (not every tick).

A *round* is one exposure of the whole population: it is complete at the tick the last agent's
window of that exposure closes (agents at graph distance ``d`` from a demonstrator lag ``d``
ticks). At that tick the model collects one row of model reporters and one row per agent.
The agents' values are those of their last finished exposure, i.e. of the exposures table's
rows, so the two agree (an agent more than ``ticks_per_exposure`` ticks ahead of the deepest
one may already have finished the next exposure; its row then says so in ``exposure``).

The frames are indexed the Mesa way: ``get_model_vars_dataframe()`` has one row per round, in
order; ``get_agent_vars_dataframe()`` is indexed by ``(Step, AgentID)``, where ``Step`` is the
tick of the round (when the model steps tick by tick) or the round number (when it steps
exposure by exposure, see :class:`~culture_sim.model.model.CultureModel`'s ``step_by``).

``tradition`` is the exposures table's label (:mod:`~culture_sim.measures.traditions`: a
demonstrator's id, or an emergent class ``e1``, ``e2``, ...); ``majority_share`` is the share of
the imitators performing the most common one. ``acquired`` and ``distance`` are the exposures
table's (``None`` for a demonstrator's ``acquired``). ``traditions`` and ``consensus`` are
computed as in ``runs.csv``, over the behaviour classes of the imitators' last exposures.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .. import measures

__all__ = ["MODEL_REPORTERS", "AGENT_REPORTERS", "RoundValues", "round_ticks", "round_values"]

#: Model reporter -> the model attribute it reads (set before every collection).
MODEL_REPORTERS = {
    "exposure": "reported_exposure",
    "generation": "reported_generation",
    "tick": "tick",
    "mean_error": "mean_error",
    "traditions": "traditions",
    "consensus": "consensus",
    "majority_share": "majority_share",
}

#: Agent reporter -> the :class:`~culture_sim.model.agents.ArmAgent` attribute it reads.
AGENT_REPORTERS = {
    "agent": "name",
    "exposure": "exposure",
    "error": "error",
    "library_keys": "library_keys",
    "distinct_actions": "distinct_actions",
    "model": "attended",
    "tradition": "tradition",
    "acquired": "acquired",
    "distance": "generation",
    "phase_identity_to_origin": "phase_identity_to_origin",
}


def round_ticks(stages: list[tuple[int, int, dict]], T: int) -> list[tuple[int, int, int]]:
    """``(tick, stage, exposure)`` of every round of a run, in time order.

    Round ``e`` of a stage completes when the last window numbered ``e`` of that stage's plan
    (``{agent: (mode, start, windows)}``) closes, at ``start + (e + 1) * T``.

    Examples:
        >>> round_ticks([(0, 146, {0: (1, 0, 2), 1: (2, 1, 2), 2: (2, 2, 2)})], 72)
        [(74, 0, 0), (146, 0, 1)]
    """
    out = []
    for k, (_, _, plan) in enumerate(stages):
        n = len(plan)
        start = np.fromiter((s for _, s, _ in plan.values()), dtype=np.int64, count=n)
        windows = np.fromiter((w for _, _, w in plan.values()), dtype=np.int64, count=n)
        order = np.argsort(windows, kind="stable")
        # the latest start among the agents of as many windows as the k-th in order, or more
        latest = np.maximum.accumulate(start[order][::-1])[::-1]
        e = np.arange(int(windows.max(initial=0)))
        last = latest[np.searchsorted(windows[order], e, side="right")]  # agents with w > e
        out.extend(zip((last + (e + 1) * T).tolist(), [k] * len(e), e.tolist(), strict=True))
    return out


class RoundValues(NamedTuple):
    """The model reporters' values computed at the end of a round."""

    mean_error: float | None
    majority_share: float | None
    traditions: int | None
    consensus: float | None


def round_values(errors, imitators, latest, history, last_behaviours, ids, step, with_measures):
    """The model reporters of a round from what the imitators' rows say so far.

    ``errors``: ``(sum, count)`` of the imitators' window errors in the round's exposure;
    ``latest``, ``history``: the recorder's (:mod:`culture_sim.model.recorder`).
    ``majority_share`` is the share of the imitators that have finished an exposure
    performing the most common tradition; ``traditions`` and ``consensus`` are computed as
    in ``runs.csv``, over the behaviour classes of their last exposures (with measures).
    """
    total, count = errors
    mean_error = float(total / count) if count else None
    done = imitators[latest.exposure[imitators] >= 0]
    majority_share = None
    if done.size:
        codes = history.tradition[done, latest.exposure[done]]
        majority_share = float(np.bincount(codes[codes >= 0]).max(initial=0) / done.size)
    last = [last_behaviours[ids[i]] for i in done.tolist()]
    if with_measures and last:
        labels = measures.behaviour_classes(last, step=step)
        return RoundValues(
            mean_error, majority_share, int(labels.max()) + 1, measures.consensus(labels)
        )
    return RoundValues(mean_error, majority_share, None, None)
