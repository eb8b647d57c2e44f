"""The scenario file, as pydantic v2 models (every key, its type and its default).

Every model forbids unknown keys. ``culture-sim schema`` prints :func:`json_schema`, the JSON
Schema generated from these models, for editors. Structural checks that need more than one
field (behaviours against their arm, edges against the agent ids, the protocol against the
graph) are in :mod:`culture_sim.scenario.parts`, run by :func:`~culture_sim.scenario.load_scenario`
before anything runs.

- :mod:`~culture_sim.scenario.schema.scenario`: :class:`Scenario`, :func:`json_schema`;
- :mod:`~culture_sim.scenario.schema.learning`: ``alice``, ``transmission``, ``turnover``;
- :mod:`~culture_sim.scenario.schema.agents`: ``agents``, ``population``, schedules;
- :mod:`~culture_sim.scenario.schema.graphs`: ``graph``;
- :mod:`~culture_sim.scenario.schema.study`: ``measures``, ``output``, ``design``, ``inference``;
- :mod:`~culture_sim.scenario.schema.common`: strict models, lengths, agent ids.

Every public name is importable from here.

Examples:
    >>> s = Scenario.model_validate({"name": "x", "agents": [
    ...     {"id": "m", "lengths": [20, 20, 20], "behaviour": "paper.c"},
    ...     {"id": "i", "lengths": [20, 20, 20]}]})
    >>> s.graph.kind, s.alice.looseness, s.replicates
    ('chain', 0.1, 1)
"""

from .agents import AgentEntry, Demonstrator, Embodiment, Population, ScheduleChange, ScheduleRule
from .common import MAX_BEHAVIOUR_CHARS, agent_id_problem
from .graphs import (
    ChainGraph,
    CompleteGraph,
    EdgesGraph,
    FileGraph,
    GeneratorGraph,
    RingGraph,
    StarGraph,
)
from .learning import (
    AliceBlock,
    AliceOverride,
    MetricBlock,
    TransmissionBlock,
    TransmissionOverride,
    TurnoverBlock,
)
from .scenario import UNION_TAGS, Scenario, json_schema
from .study import (
    CurveStatistic,
    DesignBlock,
    InferenceBlock,
    MeasuresBlock,
    OutputBlock,
    Prior,
    RangeParameter,
    ValuesParameter,
)

__all__ = [
    "Scenario",
    "AgentEntry",
    "AliceBlock",
    "AliceOverride",
    "MetricBlock",
    "ScheduleRule",
    "ScheduleChange",
    "Population",
    "Embodiment",
    "Demonstrator",
    "OutputBlock",
    "TransmissionBlock",
    "TransmissionOverride",
    "TurnoverBlock",
    "DesignBlock",
    "RangeParameter",
    "ValuesParameter",
    "MeasuresBlock",
    "InferenceBlock",
    "Prior",
    "CurveStatistic",
    "ChainGraph",
    "RingGraph",
    "StarGraph",
    "CompleteGraph",
    "EdgesGraph",
    "GeneratorGraph",
    "FileGraph",
    "json_schema",
    "UNION_TAGS",
    "MAX_BEHAVIOUR_CHARS",
    "agent_id_problem",
]
