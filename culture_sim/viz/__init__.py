"""The browser view: a Mesa SolaraViz page of arms, paint traces and the observation graph.

``culture-sim view SCENARIO.yaml`` calls :func:`culture_sim.viz.app.serve`. The page needs the
``[viz]`` extra (``pip install 'culture-sim[viz]'``); nothing in the core imports this package.
Pictures are drawn with the primitives of :mod:`culture_sim.figures.draw` (one way to draw an arm, a
trace, a graph), shared with the results folders' figures.

Modules:
    view: :class:`~culture_sim.viz.view.ViewModel`, the Mesa model the page steps, with the
        page's own small history buffer (no Solara).
    components: the Solara components of the page.
    app: the page (``Page``) and :func:`~culture_sim.viz.app.serve`.
"""

import warnings

# Mesa 3.3's ComponentsView trips Solara's hook checker (fixed in Mesa 3.5): not ours to fix.
# Set here, before app.py imports mesa.visualization, where the check runs.
warnings.filterwarnings("ignore", message=".*found despite early return", category=UserWarning)
