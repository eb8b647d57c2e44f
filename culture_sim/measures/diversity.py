"""Emergence and diversity (the emergence columns of ``runs.csv``, docs/measures.md).

Per run: :func:`emergence` (``traditions``, ``diversity_shannon``, ``diversity_simpson``,
``consensus`` of the behaviour classes, :mod:`~culture_sim.measures.classes`). Across
replicates: :func:`diversity_over_runs`. Over the exposures of a run:
:func:`tradition_survival`.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np

from .classes import behaviour_classes
from .metrics import TRADITION_THRESHOLD, clean_float

__all__ = [
    "EMERGENCE_COLUMNS",
    "diversity_shannon",
    "diversity_simpson",
    "consensus",
    "emergence",
    "diversity_over_runs",
    "tradition_survival",
]

#: The emergence columns of ``runs.csv`` (besides ``converged_tick``).
EMERGENCE_COLUMNS = ("traditions", "diversity_shannon", "diversity_simpson", "consensus")


def _shares(labels: Iterable[int]) -> np.ndarray:
    counts = np.bincount(np.asarray(list(labels), dtype=np.int64))
    counts = counts[counts > 0]
    return counts / counts.sum()


def diversity_shannon(labels: Iterable[int]) -> float | None:
    """Shannon index ``-sum_k p_k ln p_k`` of class shares (0 when everyone is alike).

    Examples:
        >>> diversity_shannon([0, 0, 0]), round(diversity_shannon([0, 1, 2, 3]), 4)
        (0.0, 1.3863)
    """
    p = _shares(labels)
    return None if p.size == 0 else clean_float(-(p * np.log(p)).sum())


def diversity_simpson(labels: Iterable[int]) -> float | None:
    """Gini-Simpson index ``1 - sum_k p_k^2``: the chance two random agents differ.

    Examples:
        >>> diversity_simpson([0, 0, 0]), diversity_simpson([0, 0, 1, 1])
        (0.0, 0.5)
    """
    p = _shares(labels)
    return None if p.size == 0 else clean_float(1.0 - (p * p).sum())


def consensus(labels: Iterable[int]) -> float | None:
    """Share of agents in the largest class.

    Examples:
        >>> consensus([0, 0, 1, 2])
        0.5
    """
    p = _shares(labels)
    return None if p.size == 0 else clean_float(p.max())


def emergence(
    behaviours: Sequence[tuple[Sequence[float], np.ndarray]],
    threshold: float = TRADITION_THRESHOLD,
    step: int = 10,
) -> dict:
    """``traditions``, ``diversity_shannon``, ``diversity_simpson``, ``consensus`` of a run.

    Args:
        behaviours: The agents' last-exposure behaviours, ``[(lengths, actions), ...]``.
        threshold: See :func:`behaviour_classes`.
        step: Joint angle step in degrees.

    Returns:
        The four columns; all ``None`` when there are no behaviours.

    Examples:
        >>> a = np.array([[10, 0, 0]] * 6)
        >>> emergence([((20, 20, 20), a)] * 3)
        {'traditions': 1, 'diversity_shannon': 0.0, 'diversity_simpson': 0.0, 'consensus': 1.0}
    """
    if not behaviours:
        return dict.fromkeys(EMERGENCE_COLUMNS)
    labels = behaviour_classes(behaviours, threshold, step)
    return {
        "traditions": int(labels.max()) + 1,
        "diversity_shannon": diversity_shannon(labels),
        "diversity_simpson": diversity_simpson(labels),
        "consensus": consensus(labels),
    }


def diversity_over_runs(
    runs: Sequence[Sequence[tuple[Sequence[float], np.ndarray]]],
    threshold: float = TRADITION_THRESHOLD,
    step: int = 10,
) -> dict:
    """How many different proto-cultures the replicates of one setting produce.

    Each run contributes its *emergent behaviour*: a member of its largest class (the first
    agent in it). These are classed with :func:`behaviour_classes` and summarised over runs.

    Args:
        runs: Per run, the agents' last-exposure behaviours ``[(lengths, actions), ...]``
            (runs without behaviours are skipped).
        threshold: See :func:`behaviour_classes`.
        step: Joint angle step in degrees.

    Returns:
        ``runs`` (counted), ``behaviours`` (distinct emergent behaviours),
        ``diversity_shannon``, ``diversity_simpson`` and ``consensus`` (share of runs sharing the
        most common emergent behaviour); ``None`` values when no run counts.

    Examples:
        >>> one, two = np.array([[10, 0]] * 4), np.array([[0, -10]] * 4)
        >>> d = diversity_over_runs([[((20, 20), one)] * 3, [((20, 20), two)], [((20, 20), one)]])
        >>> d["runs"], d["behaviours"], round(d["diversity_simpson"], 4), round(d["consensus"], 4)
        (3, 2, 0.4444, 0.6667)
    """
    emergent = []
    for run in runs:
        if not run:
            continue
        labels = behaviour_classes(run, threshold, step)
        biggest = int(np.argmax(np.bincount(labels)))
        emergent.append(run[int(np.argmax(labels == biggest))])
    if not emergent:
        return {
            "runs": 0,
            "behaviours": None,
            "diversity_shannon": None,
            "diversity_simpson": None,
            "consensus": None,
        }
    labels = behaviour_classes(emergent, threshold, step)
    return {
        "runs": len(emergent),
        "behaviours": int(labels.max()) + 1,
        "diversity_shannon": diversity_shannon(labels),
        "diversity_simpson": diversity_simpson(labels),
        "consensus": consensus(labels),
    }


def tradition_survival(
    exposures: Sequence[int], carried: Sequence[bool], oldest_birth: Sequence[int]
) -> int | None:
    """Complete replacements of the population the final majority tradition has outlived.

    The tradition's tenure starts at the earliest exposure from which, up to the last, at
    least one imitator performs it in every exposure (``carried``). Counting from there, a
    *complete replacement* is reached at the first exposure at which every imitator arrived
    after the previous mark (the tenure's start, then each replacement reached).

    Args:
        exposures: The exposures, in order.
        carried: Per exposure, whether some imitator performs the final majority tradition.
        oldest_birth: The earliest arrival (``birth``) among the imitators in each exposure.

    Returns:
        The number of complete replacements (``None`` without exposures).

    Examples:
        >>> # carried from exposure 2 on; everybody is new by 3, and again by 5
        >>> tradition_survival(range(6), [True, False] + [True] * 4, [0, 0, 0, 3, 3, 5])
        2
    """
    exposures, carried = list(exposures), list(carried)
    if not exposures:
        return None
    k = len(exposures) - 1
    while k > 0 and carried[k - 1]:
        k -= 1
    mark, count = exposures[k], 0
    for exposure, oldest in zip(exposures[k:], list(oldest_birth)[k:], strict=True):
        if oldest > mark:
            count += 1
            mark = exposure
    return count
