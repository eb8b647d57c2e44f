"""The Mesa layer: arms as agents on an observation graph, stepped by an engine."""

from .agents import AgentSpec, ArmAgent, EmbodimentSchedule
from .model import CultureModel, RunResult

__all__ = ["AgentSpec", "ArmAgent", "CultureModel", "EmbodimentSchedule", "RunResult"]
