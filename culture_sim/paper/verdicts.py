"""The paper's experiments, and the claims measured from them with their verdicts.

Shared by :mod:`~culture_sim.paper.reproduce` (which runs the experiments and writes the
report) and :mod:`~culture_sim.paper.claims` (which measures each claim from the tables).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = [
    "EXPERIMENTS",
    "STUDIES",
    "Experiment",
    "Claim",
    "FIGURE_DPI",
    "REPRODUCED",
    "PARTLY",
    "NOT_REPRODUCED",
    "MOST",
    "SOME",
    "share_rule",
    "SEED_CHECKED",
    "CHECK_SEEDS",
    "listed",
]

#: Resolution of the report's figures (legible on screen and in print).
FIGURE_DPI = 150

REPRODUCED, PARTLY, NOT_REPRODUCED = "reproduced", "partly", "not reproduced"
#: Share of seeds that must show a per-run outcome for "reproduced" (else "partly" when at
#: least :data:`SOME` of them do). The paper shows one run; we ask for most of ten.
MOST, SOME = 0.8, 0.5


@dataclass(frozen=True)
class Experiment:
    """One paper experiment: its scenario file and its reduced (``--quick``) version.

    ``folder``: ``paper`` (``scenarios/paper/``), or a sibling folder of it such as
    ``studies`` for the studies beyond the paper that the report carries (:data:`STUDIES`).
    """

    key: str
    file: str
    title: str
    quick: tuple[str, ...] = ()
    folder: str = "paper"


EXPERIMENTS: list[Experiment] = [
    Experiment("fig4", "fig4_behaviours.yaml", "§6.1 Fig. 4: the model behaviours"),
    Experiment(
        "s7_1",
        "s7_1_loose_matching.yaml",
        "§7.1 Fig. 5: loose vs exact matching",
        ("replicates=4", "exposures=6"),
    ),
    Experiment(
        "s7_2",
        "s7_2_synchronisation.yaml",
        "§7.2 Fig. 6: synchronisation vs none",
        ("replicates=4", "exposures=6"),
    ),
    Experiment(
        "s7_3",
        "s7_3_proprioception.yaml",
        "§7.3 Fig. 7: proprioception vs none",
        ("replicates=4", "exposures=6"),
    ),
    Experiment("s7_4_growth", "s7_4_growth.yaml", "§7.4 Fig. 8: growth", ("replicates=3",)),
    Experiment(
        "s7_4_shrink",
        "s7_4_shrink_regrow.yaml",
        "§7.4 Fig. 9: shrink and regrow",
        ("replicates=3",),
    ),
    Experiment(
        "s8_1_fig10",
        "s8_1_chain_fig10.yaml",
        "§8.1 Fig. 10: 3-2-3 chain, pattern (b)",
        ("replicates=3",),
    ),
    Experiment(
        "s8_1_fig11",
        "s8_1_chain_fig11.yaml",
        "§8.1 Fig. 11: 3-6-3 chain, pattern (a)",
        ("replicates=3",),
    ),
    Experiment(
        "s8_1_fig12", "s8_1_chain_fig12.yaml", "§8.1 Fig. 12: 6-3-6 chain", ("replicates=3",)
    ),
    Experiment(
        "s8_2_ring6",
        "s8_2_ring6.yaml",
        "§8.2 Fig. 13: ring of 6 [15]*4",
        ("replicates=4", "exposures=30"),
    ),
    Experiment(
        "s8_2_ring6_mixed",
        "s8_2_ring6_mixed.yaml",
        "§8.2 Fig. 14: ring of 6, [20]*3 / [10]*5",
        ("replicates=4", "exposures=30"),
    ),
    Experiment(
        "s8_2_ring3",
        "s8_2_ring3.yaml",
        "§8.2 Figs. 15-16: ring of 3 [15]*4",
        ("replicates=4", "exposures=30"),
    ),
]


#: Studies beyond the paper whose sections the report also carries (no verdict: the paper has
#: no claim about them), each analysed by :data:`STUDY_SECTIONS`.
STUDIES: list[Experiment] = [
    Experiment(
        "fig10_correspondence",
        "fig10_correspondence.yaml",
        "Beyond the paper: Fig. 10 (3 -> 2 -> 3) under each correspondence mapping",
        ("replicates=2", "exposures=10"),
        folder="studies",
    ),
]


#: Experiments rerun under other master seeds, to show whether their verdict depends on it.
SEED_CHECKED = ("s7_1", "s7_2", "s7_3")
#: The other master seeds.
CHECK_SEEDS = (1001, 1002, 1003)


@dataclass
class Claim:
    """One checkable claim of docs/alice.md §9, measured.

    Attributes:
        key: Short id (``7.1``, ``8.1-fig10`` ...).
        title: Heading.
        paper: What the paper says.
        rule: The verdict rule, in words (the code below applies it).
        measured: Markdown lines with our numbers.
        verdict: :data:`REPRODUCED`, :data:`PARTLY` or :data:`NOT_REPRODUCED`.
        differences: Where we differ from the paper, and why.
        figures: ``(file name, caption)`` of the figures drawn for it.
    """

    key: str
    title: str
    paper: str
    rule: str
    measured: list[str] = field(default_factory=list)
    verdict: str = NOT_REPRODUCED
    differences: list[str] = field(default_factory=list)
    figures: list[tuple[str, str]] = field(default_factory=list)


def share_rule(share: float) -> str:
    """The verdict of a per-seed outcome seen in ``share`` of the seeds."""
    if share >= MOST:
        return REPRODUCED
    return PARTLY if share >= SOME else NOT_REPRODUCED


def listed(values, digits: int = 2) -> str:
    """Values as the report lists them: comma-separated, ``digits`` decimals, ``-`` for none.

    Examples:
        >>> listed([0.5, float("nan"), 1])
        '0.50, -, 1.00'
    """
    return ", ".join(
        "-" if v is None or (isinstance(v, float) and np.isnan(v)) else f"{v:.{digits}f}"
        for v in values
    )
