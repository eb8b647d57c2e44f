"""The parts of one run: its agents and observation graph, built and checked.

:func:`build_parts` reads the agents (:mod:`.agents`, :mod:`.population`), builds the graph
(:mod:`.graphs`) on their ids with the seed ``[seed, 2]``, leaves out the isolated imitators if
asked, and checks the agents against the graph (:mod:`.checks`). The model is built from them
(:mod:`.build`); ``culture-sim validate`` describes them.

:func:`check_scenario` builds every run's parts once, so that what only the whole scenario
shows is found when it is loaded; the parts of a scenario of one run are kept for its run
(:func:`parts_of_run`).
"""

from __future__ import annotations

import importlib.util
import json
from dataclasses import dataclass

import numpy as np

from ..model.transmission import TurnoverSettings
from .agents import agent_specs, check_generator, listed_entries, turnover_settings
from .checks import check_correspondences, check_engine, check_graph, check_prestige, drop_isolated
from .collector import paused_collection
from .errors import ScenarioError
from .graphs import build_graph
from .limits import check_run_memory
from .population import population_entries
from .runs import RunSpec, expand_runs, resolve_point
from .schema import Scenario

__all__ = ["Parts", "build_parts", "check_scenario", "parts_of_run", "structure_depends_on_seed"]


@dataclass
class Parts:
    """The agents and graph of one run.

    Attributes:
        specs: One ``AgentSpec`` per agent.
        graph: The observation graph (``u -> v``: v observes u).
        paths: The field path of each agent.
        turnover: The run's ``TurnoverSettings``, or ``None``.
    """

    specs: list
    graph: object
    paths: list[str]
    turnover: TurnoverSettings | None = None


def build_parts(sc: Scenario, seed: int) -> Parts:
    """The agents (``AgentSpec`` s) and observation graph of one run, checked.

    Raises:
        ScenarioError: A problem only the whole scenario shows (behaviour vs arm, edges vs
            ids, protocol vs graph, imitators observing nobody, ...).
    """
    data = sc.model_dump(mode="json")
    check_generator(data["alice"]["generator"], "alice.generator")
    if data["agents"] is not None:
        entries = listed_entries(data)
    else:
        entries = population_entries(data, seed)
    agents = agent_specs(sc, data, entries)
    ticks, ticks_field = agents.ticks(sc)
    check_run_memory(
        sc,
        agents=len(agents.specs),
        ticks=ticks,
        joints=max(len(s.lengths) for s in agents.specs),
        field=ticks_field,
    )
    check_engine(sc, agents.specs)
    ids = [s.id for s in agents.specs]
    graph = build_graph(data["graph"], ids, int(np.random.default_rng([seed, 2]).integers(2**31)))
    if data["isolated_imitators"] == "drop":
        agents = agents.kept(drop_isolated(agents.specs, graph))
    check_graph(sc, agents.specs, agents.paths, graph)
    check_correspondences(agents.specs, graph, agents.correspondence_paths)
    check_prestige(agents.specs, agents.transmission_paths, graph)
    return Parts(agents.specs, graph, agents.paths, turnover_settings(data, agents.specs, sc))


def structure_depends_on_seed(sc: Scenario) -> bool:
    """Whether the runs of ``sc`` may differ in their agents or graph (laid out by the seed)."""
    if sc.population is not None and sc.population.initial:
        return True
    if (
        sc.population is not None
        and sc.population.assign == "random"
        and len(sc.population.embodiments) > 1
    ):
        return True
    return sc.graph.kind == "generator" and sc.graph.seed is None


def check_scenario(scenario: Scenario) -> None:
    """Build every run's agents and graph once (no model) so that problems show at load time.

    Runs whose structure cannot differ (no random layout or graph) are checked once per point.
    """
    if scenario.output.format == "parquet":
        if importlib.util.find_spec("pyarrow") is None:
            raise ScenarioError(
                "output.format",
                "csv, or parquet with pyarrow installed: pip install 'culture-sim[parquet]'",
                "'parquet'",
            )
    runs = expand_runs(scenario)
    _checked.clear()
    with paused_collection():  # as a run's build (execute_run): little to free meanwhile
        _check_runs(scenario, runs)


def _check_runs(scenario: Scenario, runs: list[RunSpec]) -> None:
    done: set = set()
    for spec in runs:
        sc = Scenario.model_validate(spec.scenario)
        key = json.dumps(spec.scenario, sort_keys=True)
        if structure_depends_on_seed(sc):
            key += f"#{spec.seed}"
        if key in done:
            continue
        done.add(key)
        try:
            parts = build_parts(sc, spec.seed)
        except ScenarioError as e:
            if spec.point:
                # name the sweep point only when the scenario without the sweep is fine
                build_parts(resolve_point(scenario, {}), spec.seed)
                where = ", ".join(f"{k}={v!r}" for k, v in spec.point.items())
                raise ScenarioError(
                    e.path, f"{e.expected} (at the sweep point {where})", e.got
                ) from None
            raise
        if len(runs) == 1:  # kept for the run (its model building would make them again)
            _checked[_parts_key(sc, spec.seed)] = parts


#: The parts :func:`check_scenario` built for a scenario of one run, until its run takes them.
_checked: dict[str, Parts] = {}


def _parts_key(sc: Scenario, seed: int) -> str:
    return json.dumps(sc.model_dump(mode="json"), sort_keys=True) + f"#{seed}"


def parts_of_run(sc: Scenario, seed: int) -> Parts:
    """:func:`build_parts` of a run, or the parts the check of its scenario made (once).

    A population's parts take a while to make (about a second at 10,000 arms); a scenario
    of one run is checked by building them, then run (or described, by ``culture-sim
    validate``) in the same process at once. The same scenario and seed give the same parts,
    and no one else holds the ones kept, so the model may take them as its own.
    """
    if _checked:
        parts = _checked.pop(_parts_key(sc, seed), None)
        _checked.clear()
        if parts is not None:
            return parts
    return build_parts(sc, seed)
