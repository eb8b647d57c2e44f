"""The Mesa layer: arms as agents on an observation graph, stepped by an engine.

``AgentSpec`` and ``EmbodimentSchedule`` are plain data (no Mesa import); ``ArmAgent``,
``CultureModel`` and ``RunResult`` load Mesa on first use.
"""

from .specs import AgentSpec, EmbodimentSchedule

__all__ = ["AgentSpec", "ArmAgent", "CultureModel", "EmbodimentSchedule", "RunResult"]


def __getattr__(name):
    # on first use: `culture-sim validate` reads the specs, and loads no Mesa
    if name == "ArmAgent":
        from .agents import ArmAgent

        return ArmAgent
    if name in ("CultureModel", "RunResult"):
        from . import model

        return getattr(model, name)
    raise AttributeError(f"module 'culture_sim.model' has no attribute {name!r}")
