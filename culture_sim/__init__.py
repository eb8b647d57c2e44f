"""culture_sim: ALICE imitation and cultural transmission among dissimilarly embodied arms.

An implementation of Alissandrakis, Nehaniv & Dautenhahn, "Towards robot cultures?" (2004):
Rabit planar arms learn to imitate each other through correspondence libraries, as Mesa agents
on a networkx observation graph.

Examples:
    >>> from culture_sim import state_metric
    >>> state_metric([20, 20, 20], [0, 0, 0], [20, 20, 20], [0, 0, 0])
    0.0
"""

from .rabit.arm import Arm, forward_kinematics
from .rabit.behaviour import parse_behaviour
from .rabit.metrics import action_metric, effect_metric, state_metric

__version__ = "0.1.0"

__all__ = [
    "Arm",
    "CultureModel",
    "action_metric",
    "effect_metric",
    "forward_kinematics",
    "load_scenario",
    "parse_behaviour",
    "run_scenario",
    "state_metric",
]


def __getattr__(name):
    # The Mesa model and the scenario layer import heavy libraries; load them on first use so
    # that `culture-sim --help` and the mathematics stay fast to import.
    if name == "CultureModel":
        from .model.model import CultureModel

        return CultureModel
    if name == "load_scenario":
        from .scenario.load import load_scenario

        return load_scenario
    if name == "run_scenario":
        from .batch.runner import run_scenario

        return run_scenario
    raise AttributeError(f"module 'culture_sim' has no attribute {name!r}")
