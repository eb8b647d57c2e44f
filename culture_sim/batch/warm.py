"""Warm-up for the worker fork server (imported there, never by users).

The local process pool forks its workers from a server process (``forkserver``). Importing
this module in the server loads the scenario layer and the model and runs one tiny run, so
that the compiled kernels (numba, ``cache=True``) are loaded once, there: every worker forked
from it, including the replacements of a broken pool, starts warm instead of loading them on
its first run.
"""

import numpy as np

from ..model.model import CultureModel
from ..model.specs import AgentSpec
from ..scenario import build  # noqa: F401 - the run function's module

CultureModel(
    [AgentSpec("m", (20.0, 20.0), np.array([[10, 0], [0, 10]])), AgentSpec("i", (30.0,))],
    exposures=1,
    rng=0,
).run()
