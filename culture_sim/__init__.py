"""culture_sim: ALICE imitation and cultural transmission among dissimilarly embodied arms.

An implementation of Alissandrakis, Nehaniv & Dautenhahn, "Towards robot cultures?" (2004):
Rabit planar arms learn to imitate each other through correspondence libraries, as Mesa agents
on a networkx observation graph.

Examples:
    >>> from culture_sim import state_metric
    >>> state_metric([20, 20, 20], [0, 0, 0], [20, 20, 20], [0, 0, 0])
    0.0
"""

import importlib

from .version import __version__ as __version__

__all__ = [
    "Arm",
    "CultureModel",
    "ScenarioModel",
    "action_metric",
    "effect_metric",
    "forward_kinematics",
    "load_scenario",
    "parse_behaviour",
    "read_results",
    "run_scenario",
    "state_metric",
]


_RABIT = {
    "Arm": "arm",
    "forward_kinematics": "arm",
    "parse_behaviour": "behaviour",
    "action_metric": "metrics",
    "effect_metric": "metrics",
    "state_metric": "metrics",
}


def __getattr__(name):
    # Everything is loaded on first use (even numpy takes ~0.3 s to import), so that
    # `culture-sim --help` stays fast.
    if name in _RABIT:
        return getattr(importlib.import_module(f".rabit.{_RABIT[name]}", __name__), name)
    if name == "CultureModel":
        from .model.model import CultureModel

        return CultureModel
    if name == "ScenarioModel":
        from .scenario.mesa_model import ScenarioModel

        return ScenarioModel
    if name == "load_scenario":
        from .scenario.load import load_scenario

        return load_scenario
    if name == "run_scenario":
        from .run import run_scenario

        return run_scenario
    if name == "read_results":
        from .batch.read import read_results

        return read_results
    raise AttributeError(f"module 'culture_sim' has no attribute {name!r}")
