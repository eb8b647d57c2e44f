"""``culture-sim analyse``: summaries, comparisons and sensitivity indices of a results folder.

- :mod:`~culture_sim.analysis.summary`: the tables (``summary.csv``, ``comparisons.csv``,
  ``sensitivity.csv``);
- :mod:`~culture_sim.analysis.report`: ``report.md`` and its figures.
"""
