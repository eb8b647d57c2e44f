"""Measures of replication, variation, emergence and diffusion: pure functions over behaviours.

- :mod:`~culture_sim.measures.metrics`: measures of two behaviours (traces, trace distance,
  shape disparity, action identity and edit distance, ...) and the compiled traces;
- :mod:`~culture_sim.measures.fidelity`: the fidelity columns to the model and to the origin
  (``docs/measures.md``), compiled;
- :mod:`~culture_sim.measures.convergence`: when a run has converged (``converged_tick``);
- :mod:`~culture_sim.measures.periods`: minimal periods and the cyclic keys of behaviours;
- :mod:`~culture_sim.measures.classes`: behaviour classes (the traditions a set of
  behaviours forms);
- :mod:`~culture_sim.measures.diversity`: emergence and diversity of a run, across runs,
  and the survival of a tradition;
- :mod:`~culture_sim.measures.traditions`: tradition labels of behaviours, as a run goes,
  from :mod:`~culture_sim.measures.tick_codes` (tick codes, cyclic identity),
  :mod:`~culture_sim.measures.trace_shapes` (traces and shape disparities of many behaviours)
  and :mod:`~culture_sim.measures.emergent` (the emergent classes' keys and labels);
- :mod:`~culture_sim.measures.diffusion`: diffusion curves and spread over the graph
  (``docs/diffusion.md``);
- :mod:`~culture_sim.measures.acquisitions`: who acquired when and from whom, the path a
  behaviour travelled, ``t50_acquired``, the traditions table and the identity to the origin
  at the best cyclic shift.

The measures of the first six modules are exported here, but for the function
:func:`~culture_sim.measures.fidelity.fidelity` (``culture_sim.measures.fidelity`` is its
module).
"""

from .classes import behaviour_classes
from .convergence import ConvergenceDetector, converged_tick
from .diversity import (
    EMERGENCE_COLUMNS,
    consensus,
    diversity_over_runs,
    diversity_shannon,
    diversity_simpson,
    emergence,
    tradition_survival,
)
from .fidelity import FIDELITY_COLUMNS, fidelity_arrays, fidelity_columns
from .metrics import (
    TRADITION_THRESHOLD,
    action_codes,
    action_edit_distance,
    action_identity,
    distinct_actions,
    dof_in_use,
    levenshtein,
    procrustes_disparity_2d,
    replication_outcome,
    shape_disparity,
    trace,
    trace_distance,
)
from .periods import cycle_key, cyclic_key, minimal_period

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
    "fidelity_arrays",
    "fidelity_columns",
    "levenshtein",
    "minimal_period",
    "procrustes_disparity_2d",
    "replication_outcome",
    "shape_disparity",
    "trace",
    "trace_distance",
    "tradition_survival",
]
