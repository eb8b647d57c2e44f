"""``culture-sim reproduce``: the paper's experiments, their claims and verdicts.

- :mod:`~culture_sim.paper.reproduce`: runs ``scenarios/paper`` and writes the report;
- :mod:`~culture_sim.paper.claims`: the claims measured from the tables, with their rules.
"""
