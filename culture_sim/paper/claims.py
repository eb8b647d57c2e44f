"""The paper's claims measured from the tables of ``culture-sim reproduce``, with their verdicts.

Each ``analyse_*`` function reads one experiment's tables (:func:`.paper_figures.read_tables`),
measures its claim of docs/alice.md §9, decides the verdict by the rule printed with it and
draws the paper's figure: those of §6-§7 in :mod:`~culture_sim.paper.learning`, §8.1 in
:mod:`~culture_sim.paper.chains`, §8.2 in :mod:`~culture_sim.paper.rings`. :func:`analyse`
picks the function of an experiment. The studies beyond the paper have a report section each
(:data:`~culture_sim.paper.studies.STUDY_SECTIONS`).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from .chains import analyse_chain_fig10, analyse_chain_fig11, analyse_chain_fig12
from .learning import (
    analyse_fig4,
    analyse_s7_1,
    analyse_s7_2,
    analyse_s7_3,
    analyse_s7_4_growth,
    analyse_s7_4_shrink,
)
from .rings import analyse_ring
from .verdicts import Claim

__all__ = ["analyse"]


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
