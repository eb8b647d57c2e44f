"""Measures of replication, variation, emergence and diffusion: pure functions over behaviours.

- :mod:`~culture_sim.measures.fidelity`: fidelity to the model and to the origin, behaviour
  classes, periods and the emergence indices (``docs/measures.md``);
- :mod:`~culture_sim.measures.traditions`: tradition labels of behaviours, as a run goes;
- :mod:`~culture_sim.measures.diffusion`: diffusion curves and spread over the graph
  (``docs/diffusion.md``);
- :mod:`~culture_sim.measures.acquisitions`: who acquired when and from whom, the path a
  behaviour travelled, ``t50_acquired``, the traditions table and the identity to the origin
  at the best cyclic shift.

The names of :mod:`~culture_sim.measures.fidelity` are exported here, but for its function
:func:`~culture_sim.measures.fidelity.fidelity` (the module keeps that name).
"""

from .fidelity import (
    EMERGENCE_COLUMNS,
    FIDELITY_COLUMNS,
    TRADITION_THRESHOLD,
    ConvergenceDetector,
    action_codes,
    action_edit_distance,
    action_identity,
    behaviour_classes,
    consensus,
    converged_tick,
    cycle_key,
    cyclic_key,
    distinct_actions,
    diversity_over_runs,
    diversity_shannon,
    diversity_simpson,
    dof_in_use,
    emergence,
    levenshtein,
    minimal_period,
    procrustes_disparity_2d,
    replication_outcome,
    shape_disparity,
    trace,
    trace_distance,
    tradition_survival,
)

__all__ = [
    "ConvergenceDetector",
    "EMERGENCE_COLUMNS",
    "FIDELITY_COLUMNS",
    "TRADITION_THRESHOLD",
    "action_codes",
    "action_edit_distance",
    "action_identity",
    "behaviour_classes",
    "consensus",
    "converged_tick",
    "cycle_key",
    "cyclic_key",
    "distinct_actions",
    "diversity_over_runs",
    "diversity_shannon",
    "diversity_simpson",
    "dof_in_use",
    "emergence",
    "levenshtein",
    "minimal_period",
    "procrustes_disparity_2d",
    "replication_outcome",
    "shape_disparity",
    "trace",
    "trace_distance",
    "tradition_survival",
]
