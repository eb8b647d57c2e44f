"""The scenario layer: YAML scenario files -> validated settings -> run specifications.

Typical use::

    from culture_sim.scenario import load_scenario, expand_runs, execute_run
    scenario = load_scenario("scenarios/chain.yaml", overrides=["replicates=2"])
    for spec in expand_runs(scenario):
        records = execute_run(spec)     # RunRecords(exposures, run, ticks)

The names are loaded on first use, so that importing one module of the layer (the command
line imports :mod:`.errors` for every command) does not load pydantic, numpy and the model.
"""

from __future__ import annotations

import importlib

__all__ = [
    "load_scenario",
    "ScenarioError",
    "Scenario",
    "RunSpec",
    "RunRecords",
    "expand_runs",
    "count_points",
    "build_model",
    "execute_run",
    "json_schema",
    "build_graph",
    "ScenarioModel",
]

_WHERE = {
    "load_scenario": "load",
    "ScenarioError": "errors",
    "Scenario": "schema",
    "json_schema": "schema",
    "RunSpec": "runs",
    "RunRecords": "build",
    "expand_runs": "runs",
    "count_points": "runs",
    "build_model": "build",
    "execute_run": "build",
    "build_graph": "graphs",
    "ScenarioModel": "mesa_model",
}


def __getattr__(name):
    if name in _WHERE:
        return getattr(importlib.import_module(f".{_WHERE[name]}", __name__), name)
    raise AttributeError(f"module 'culture_sim.scenario' has no attribute {name!r}")
