"""Figures of a results folder: drawing primitives, the figure registry and the figures.

- :mod:`~culture_sim.figures.core`: drawing primitives (arm, trace, graph), the registry of
  figures, loading a results folder, :func:`~culture_sim.figures.core.plot_results`;
- :mod:`~culture_sim.figures.study`, :mod:`~culture_sim.figures.diffusion`,
  :mod:`~culture_sim.figures.paper`: the figures of the studies, of diffusion and of the paper.
"""
