"""The tables of a results folder and their columns (docs/results.md).

``exposures.csv`` has one row per run x agent x exposure: :data:`ID_COLUMNS`, the swept paths
whose values are scalars, then the model's :data:`culture_sim.model.model.EXPOSURE_COLUMNS`;
``runs.csv`` one row per run: the same first columns, then :data:`RUN_COLUMNS`; the diffusion
tables (:data:`DIFFUSION_TABLES`, ``docs/measures.md``) and ``ticks.csv``
(:data:`TICK_COLUMNS`, with ``output.ticks``) likewise. :class:`TableLayout` holds the
columns of one sweep's tables.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass, field

from ..measures.acquisitions import ACQUISITION_COLUMNS, TRADITION_COLUMNS
from ..scenario.build import RUN_FIELDS
from .cells import csv_line

__all__ = [
    "DIFFUSION_TABLES",
    "ID_COLUMNS",
    "RUN_COLUMNS",
    "SUMMARY_COLUMNS",
    "TABLES",
    "TICK_COLUMNS",
    "TableLayout",
]

#: Columns every table starts with (before the swept paths).
ID_COLUMNS = ["run_id", "replicate", "seed", "point_id"]
#: Run-level measures from the model (``RunRecords.run``): the scenario layer's list.
SUMMARY_COLUMNS = list(RUN_FIELDS)
#: ``runs.csv`` columns after the swept paths.
RUN_COLUMNS = ["status", "message", "wall_s", *SUMMARY_COLUMNS]
#: ``ticks.csv`` columns after ``run_id``.
TICK_COLUMNS = ["agent", "exposure", "tick", "action", "state", "tip_x", "tip_y", "error"]

#: The diffusion tables (run columns, then :mod:`culture_sim.measures.diffusion`'s columns).
DIFFUSION_TABLES = {
    "diffusion": ("exposure", "tradition", "adopters", "reachable", "share"),
    "fidelity_by_distance": (
        "distance",
        "group",
        "count",
        "action_identity_to_origin",
        "shape_disparity_to_origin",
        "action_edit_distance_to_origin",
        "phase_identity_to_origin",
        "acquired_share",
    ),
    "transmission": ("agent", "exposure", "model", "tradition", "model_tradition", "same_class"),
    "acquisitions": ACQUISITION_COLUMNS,
    "traditions": TRADITION_COLUMNS,
}
TABLES = ("exposures", "runs", "ticks", *DIFFUSION_TABLES)


@dataclass(frozen=True)
class TableLayout:
    """The columns of the three tables of one sweep (small: sent along with every run).

    Attributes:
        swept: The swept (and designed) dotted paths, one column each in every table, in
            sweep order.
        exposure_columns: The model's per agent x exposure columns.
        ticks: Whether the per-tick table is written.
        texts: For the paths whose values are mappings or lists: the short text written for
            each value, keyed by its canonical JSON
            (:attr:`culture_sim.scenario.design.PointTexts.values`); scalar values are
            written as they are.
    """

    swept: tuple[str, ...]
    exposure_columns: tuple[str, ...]
    ticks: bool = False
    texts: Mapping[str, Mapping[str, str]] = field(default_factory=dict)

    def values(self, point: Mapping) -> list:
        """The cells of the swept columns for a run at ``point``."""
        return [
            _point_text(self.texts[p], point.get(p)) if p in self.texts else point.get(p)
            for p in self.swept
        ]

    def header(self, table: str) -> str:
        """The header line of ``table`` (``exposures``, ``runs`` or ``ticks``)."""
        if table == "exposures":
            return csv_line([*ID_COLUMNS, *self.swept, *self.exposure_columns])
        if table == "runs":
            return csv_line([*ID_COLUMNS, *self.swept, *RUN_COLUMNS])
        if table == "ticks":
            return csv_line([*ID_COLUMNS, *self.swept, *TICK_COLUMNS])
        if table in DIFFUSION_TABLES:
            return csv_line([*ID_COLUMNS, *self.swept, *DIFFUSION_TABLES[table]])
        raise ValueError(f"unknown table {table!r}")

    def tables(self) -> tuple[str, ...]:
        """The tables this sweep writes."""
        return tuple(t for t in TABLES if self.ticks or t != "ticks")


def _point_text(texts: Mapping[str, str], value) -> str:
    """The short text of a swept mapping or list (its JSON if the sweep did not list it)."""
    key = json.dumps(value, sort_keys=True, separators=(",", ":"), default=str)
    return texts.get(key, key)
