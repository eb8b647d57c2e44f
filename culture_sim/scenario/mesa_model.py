"""``ScenarioModel``: a CultureModel built from a scenario, with scalar keyword parameters.

This is the model class for Mesa's own tools (``mesa.batch_run``; SolaraViz through its
subclass :class:`culture_sim.viz.view.ViewModel`, see ``docs/viz.md``): everything is
a keyword argument, and one :meth:`~culture_sim.model.model.CultureModel.step` is one exposure
of the whole population (``step_by="exposure"``), so a run ends in a few dozen steps and
``running`` turns False at its end::

    import mesa
    from culture_sim import ScenarioModel

    results = mesa.batch_run(
        ScenarioModel,
        parameters={"scenario": "scenarios/chain.yaml", "looseness": [0.0, 0.1],
                    "replicate": range(3)},
        number_processes=1,
    )

Every outcome holds the model reporters (``mean_error``, ``traditions``, ``consensus``,
``majority_share``, ...) and the agent reporters of the last exposure.
"""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import numpy as np

from ..model.model import CultureModel
from .build import _points, derive_seed, model_arguments, resolve_point
from .errors import ScenarioError
from .load import (
    EMBEDDED_DEFAULT,
    check_path,
    load_scenario,
    parse_path,
    set_path,
    validate_data,
)
from .schema import AliceBlock, Scenario

__all__ = ["ScenarioModel", "parameter_path"]


def parameter_path(name: str) -> str:
    """The scenario path a keyword parameter sets.

    A top-level key names itself, an ``alice`` key is looked up in ``alice``, and a dotted
    path (``"graph.params.p"``, passed with ``**{...}``) is taken as it is.

    Examples:
        >>> parameter_path("exposures"), parameter_path("looseness")
        ('exposures', 'alice.looseness')
    """
    if "." in name or "[" in name or name in Scenario.model_fields:
        return name
    if name in AliceBlock.model_fields:
        return f"alice.{name}"
    raise ScenarioError(
        f"ScenarioModel({name}=...)",
        "a top-level scenario key, a key of alice, or a dotted path",
        name,
    )


class ScenarioModel(CultureModel):
    """Replicate ``replicate`` of a scenario, as a Mesa model.

    Args:
        scenario: A scenario file's path, or its content as a mapping (default: the packaged
            quickstart).
        replicate: Which replicate's seed to use (as in ``runs.csv``; any number >= 0).
        point: Which point of the scenario's own ``sweep`` grid (0-based, grid order); a
            swept path given as a parameter leaves the grid.
        rng: A seed or generator instead of the replicate's seed (what ``mesa.batch_run``
            passes as ``rng=[...]`` on Mesa 3.5); ``None`` keeps the replicate's seed, so the
            model runs exactly as that run of ``culture-sim run``.
        step_by: ``exposure`` (default) or ``tick``: what one step advances.
        **params: Scenario values: top-level keys (``exposures=5``, ``seed=3``), keys of
            ``alice`` (``looseness=0.1``, ``proposals=2``) or dotted paths
            (``**{"graph.params.p": 0.2}``), checked as if written in the file.

    Raises:
        ScenarioError: A parameter the scenario does not have, or a value it refuses.
    """

    def __init__(
        self,
        scenario: str | Path | dict = EMBEDDED_DEFAULT,
        replicate: int = 0,
        *,
        point: int = 0,
        rng=None,
        step_by: str = "exposure",
        **params: Any,
    ):
        if isinstance(scenario, dict):
            raw, source, display = copy.deepcopy(scenario), None, None
        elif not isinstance(scenario, str | Path):
            # e.g. Mesa 3.5's SolaraViz, whose Reset passes its own Scenario as `scenario`
            raise ScenarioError(
                "ScenarioModel(scenario=...)",
                "a scenario file's path or a mapping (for SolaraViz, use "
                "culture_sim.viz.view.ViewModel, whose scenario parameter is `source`)",
                type(scenario).__name__,
            )
        else:
            base = load_scenario(scenario, check=False)
            raw, source = copy.deepcopy(base._raw), base._source
            display = str(scenario)
        for name, value in params.items():
            path = parameter_path(name)
            parts = parse_path(path)
            problem = check_path(parts)
            if problem:
                raise ScenarioError(f"ScenarioModel({name}=...)", problem, file=display)
            set_path(raw, parts, copy.deepcopy(value))
            # a parameter replaces the scenario's own sweep of that path
            sweep = raw.get("sweep") or {}
            for swept in [p for p in sweep if parse_path(p) == parts]:
                del sweep[swept]
        sc = validate_data(raw, file=display)
        sc._source = source
        points = _points(sc)
        if not 0 <= int(point) < len(points):
            raise ScenarioError("point", f"an integer in 0..{len(points) - 1}", repr(point))
        if int(replicate) < 0:
            raise ScenarioError("replicate", "an integer >= 0", repr(replicate))
        values = points[int(point)]
        #: The scenario of this model's point (plain ``Scenario``, no sweep).
        self.resolved_scenario = resolve_point(sc, values)
        if rng is None:
            seed = derive_seed(sc.seed, values, int(replicate))
        elif isinstance(rng, int | np.integer):
            seed = int(rng)
        else:
            seed = int(np.random.default_rng(rng).integers(2**63))
        #: The seed this model runs with (structure and dynamics).
        self.run_seed = seed
        self.replicate = int(replicate)
        self.point = dict(values)
        try:
            arguments = model_arguments(self.resolved_scenario, seed)
        except ScenarioError as e:
            raise e.with_file(display) if display else e from None
        super().__init__(**self.adjust_arguments(arguments), step_by=step_by)

    def adjust_arguments(self, arguments: dict) -> dict:
        """The CultureModel arguments this model is built with, from the scenario's.

        Called once, before the model exists; a subclass adjusts the built agents or options
        here (the browser view sets its sliders on every imitator). The default keeps them.
        """
        return arguments
