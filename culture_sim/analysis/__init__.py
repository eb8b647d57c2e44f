"""``culture-sim analyse``: summaries, comparisons and sensitivity indices of a results folder.

- :mod:`~culture_sim.analysis.folder`: the runs of a folder and their measures;
- :mod:`~culture_sim.analysis.intervals`: a mean's interval (Student's t or BCa);
- :mod:`~culture_sim.analysis.summary`: ``summary.csv`` (and every public name of the three
  below and the two above);
- :mod:`~culture_sim.analysis.comparisons`: ``comparisons.csv``;
- :mod:`~culture_sim.analysis.sensitivity`: ``sensitivity.csv``;
- :mod:`~culture_sim.analysis.report`: ``report.md`` and its figures;
- :mod:`~culture_sim.analysis.command`: :func:`analyse`, which locks a folder and writes both.
"""

from .command import analyse
from .folder import AnalysisError
from .intervals import SEED

__all__ = ["SEED", "AnalysisError", "analyse"]
