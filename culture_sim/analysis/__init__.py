"""``culture-sim analyse``: summaries, comparisons and sensitivity indices of a results folder.

- :mod:`~culture_sim.analysis.summary`: the tables (``summary.csv``, ``comparisons.csv``,
  ``sensitivity.csv``);
- :mod:`~culture_sim.analysis.report`: ``report.md`` and its figures;
- :mod:`~culture_sim.analysis.command`: :func:`analyse`, which locks a folder and writes both.
"""

from .command import analyse
from .summary import SEED, AnalysisError

__all__ = ["SEED", "AnalysisError", "analyse"]
