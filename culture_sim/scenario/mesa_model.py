"""``ScenarioModel``: a CultureModel built from a scenario, with keyword parameters.

This is the model class for Mesa's own tools (``mesa.batch_run``; SolaraViz through its
subclass :class:`culture_sim.viz.view.ViewModel`, see ``docs/viz.md``): everything is
a keyword argument, and one :meth:`~culture_sim.model.model.CultureModel.step` is one exposure
of the whole population (``step_by="exposure"``), so a run ends in a few dozen steps and
``running`` turns False at its end::

    import mesa
    from culture_sim import ScenarioModel

    results = mesa.batch_run(
        ScenarioModel,
        parameters={"scenario": "scenarios/sweep.yaml", "looseness": [0.0, 0.1],
                    "replicate": range(3)},
        number_processes=1,
    )

A keyword names a top-level key (``exposures``), a key of one block of settings (its short
name: ``looseness``, ``conformity``, ``noise``, ``choice``, ``every``, ...) or a dotted path
(``**{"graph.params.p": 0.2}``). A keyword on a path the scenario sweeps (or its design
draws) picks that point of the scenario, with the seed ``culture-sim run`` gives it; any other
is a setting, as ``--set`` is. So ``batch_run`` over the scenario's own sweep makes the runs
of ``culture-sim run``, row for row. Every outcome holds the model reporters
(``mean_error``, ``traditions``, ``consensus``, ``majority_share``, ...) and the agent
reporters of the last exposure.
"""

from __future__ import annotations

import copy
import difflib
from pathlib import Path
from typing import Any

import numpy as np

from ..model.model import CultureModel
from .build import model_arguments, plain_value
from .errors import ScenarioError
from .load import EMBEDDED_DEFAULT, load_scenario
from .paths import LAYOUT_KEYS, check_path, expects_mapping, parse_path, set_path, short_names
from .runs import find_point, resolve_point, run_seed
from .schema import Scenario
from .validate import validate_data

__all__ = ["ScenarioModel", "parameter_path"]


def parameter_path(name: str) -> str:
    """The scenario path a keyword parameter sets.

    A top-level key names itself, a key of one block of settings (:func:`.paths.short_names`)
    is short for its path there, and a dotted path (``"graph.params.p"``, passed with
    ``**{...}``) is taken as it is.

    Raises:
        ScenarioError: A key of several blocks (ambiguous) or of none, saying which are
            accepted.

    Examples:
        >>> parameter_path("exposures"), parameter_path("looseness"), parameter_path("every")
        ('exposures', 'alice.looseness', 'turnover.every')
    """
    if "." in name or "[" in name or name in Scenario.model_fields:
        return name
    names = short_names()
    paths = names.get(name, ())
    if len(paths) == 1:
        return paths[0]
    where = f"ScenarioModel({name}=...)"
    if paths:
        blocks = " and ".join(p.split(".")[0] for p in paths)
        spelled = " or ".join(f"**{{{p!r}: ...}}" for p in paths)
        raise ScenarioError(where, f"a full path ({name} is a key of {blocks}): {spelled}")
    close = difflib.get_close_matches(name, [*Scenario.model_fields, *names], n=1)
    tops = ", ".join(k for k in Scenario.model_fields if k not in LAYOUT_KEYS)
    shorts = ", ".join(k for k, p in names.items() if len(p) == 1)
    raise ScenarioError(
        where,
        f"a top-level key ({tops}), a key of one block ({shorts}), or a dotted path passed "
        "with **{...}",
        f"{name!r} (did you mean {close[0]}?)" if close else repr(name),
    )


class ScenarioModel(CultureModel):
    """Replicate ``replicate`` of a point of a scenario, as a Mesa model.

    Keyword parameters on paths the scenario sweeps (or its ``design`` draws) say which point
    of the scenario this is: the model is the run of ``culture-sim run`` for that point and
    replicate, with its seed. A value off the sweep's grid makes a point of its own, whose
    seed is the one ``culture-sim run`` gives it once the value is added to the sweep (seeds
    depend on the swept values only: :mod:`culture_sim.scenario.runs`). Other keywords are
    settings, as ``culture-sim run --set PATH=VALUE`` is: they keep the seed.

    Args:
        scenario: A scenario file's path, or its content as a mapping (default: the packaged
            quickstart).
        replicate: Which replicate's seed to use (as in ``runs.csv``; any number >= 0).
        point: Which of the scenario's points that have the given values (0-based, in the
            order of ``points.csv``; default the first). With no swept path given, the
            ``point_id`` itself.
        rng: A seed or generator instead of the replicate's seed (what ``mesa.batch_run``
            passes as ``rng=[...]`` on Mesa 3.5); ``None`` keeps the replicate's seed, so the
            model runs exactly as that run of ``culture-sim run``.
        step_by: ``exposure`` (default) or ``tick``: what one step advances.
        **params: Scenario values, checked as if written in the file: top-level keys
            (``exposures=5``, ``seed=3``), keys of one block (``looseness=0.1``,
            ``conformity=3``, ``noise=0.01``, ``choice="uniform"``, ``every=2``; see
            :func:`parameter_path`) or dotted paths (``**{"graph.params.p": 0.2}``). A
            mapping is given as one (``turnover={"every": 2, "count": 1}``; to
            ``mesa.batch_run``, as a list of mappings, since it iterates a mapping's keys).

    Attributes:
        point: The point's values (``path -> value``, as in ``points.csv``).
        point_id: Its ``point_id`` in the scenario's results (``None``: off the grid).
        run_seed: The seed it runs with.
        resolved_scenario: The scenario of the point (no sweep), with the settings.

    Raises:
        ScenarioError: A parameter the scenario does not have, an ambiguous short name, or a
            value it refuses.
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
        raw, source, display = _raw_scenario(scenario)
        settings, given = _settings_and_point(raw, params, display)
        for parts, value in settings.items():
            set_path(raw, list(parts), copy.deepcopy(value))
        sc = validate_data(raw, file=display)
        sc.set_origin(source)
        if int(replicate) < 0:
            raise ScenarioError("replicate", "an integer >= 0", repr(replicate))
        values, self.point_id = find_point(sc, given, point)
        #: The scenario of this model's point (plain ``Scenario``, no sweep).
        self.resolved_scenario = resolve_point(sc, values)
        if rng is None:
            seed = run_seed(sc, values, int(replicate))
        elif isinstance(rng, int | np.integer):
            seed = int(rng)
        else:
            seed = int(np.random.default_rng(rng).integers(2**63))
        #: The seed this model runs with (structure and dynamics).
        self.run_seed = seed
        self.replicate = int(replicate)
        self.point = values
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


def _raw_scenario(scenario) -> tuple[dict, str | None, str | None]:
    """``(content, source path, name in errors)`` of a scenario file or mapping."""
    if isinstance(scenario, dict):
        return copy.deepcopy(scenario), None, None
    if not isinstance(scenario, str | Path):
        # e.g. Mesa 3.5's SolaraViz, whose Reset passes its own Scenario as `scenario`
        raise ScenarioError(
            "ScenarioModel(scenario=...)",
            "a scenario file's path or a mapping (for SolaraViz, use "
            "culture_sim.viz.view.ViewModel, whose scenario parameter is `source`)",
            type(scenario).__name__,
        )
    base = load_scenario(scenario, check=False)
    return copy.deepcopy(base.raw), base.source, str(scenario)


def _settings_and_point(raw: dict, params: dict, display) -> tuple[dict, dict]:
    """The keywords as settings (``parts -> value``) and point values (``path -> value``).

    A keyword on a path the scenario sweeps or draws is a point value, under the path as the
    scenario spells it. Every value is checked as if written in the file.
    """
    sc = validate_data(raw, file=display)
    varied = [*sc.sweep, *(sc.design.parameters if sc.design else ())]
    varied_parts = {tuple(parse_path(p)): p for p in varied}
    settings: dict[tuple, Any] = {}
    given: dict[str, Any] = {}
    for name, value in params.items():
        value = plain_value(value)
        where = f"ScenarioModel({name}=...)"
        parts = tuple(parse_path(parameter_path(name)))
        problem = check_path(list(parts))
        if problem:
            raise ScenarioError(where, problem, file=display)
        if isinstance(value, str) and expects_mapping(list(parts)):
            raise ScenarioError(
                where,
                "a mapping (mesa.batch_run iterates a mapping given as a parameter over its "
                f"keys: pass it as a list of one mapping, {name!r}: [{{...}}])",
                repr(value),
                file=display,
            )
        inside = [p for q, p in varied_parts.items() if parts[: len(q)] == q != parts]
        if inside:
            raise ScenarioError(
                where,
                f"a path outside the swept {inside[0]} (the sweep sets all of it: give "
                f"{inside[0]} itself, as a mapping)",
                file=display,
            )
        if parts in varied_parts:
            given[varied_parts[parts]] = value
        else:
            settings[parts] = value
    probe = {k: v for k, v in raw.items() if k not in LAYOUT_KEYS}
    for parts, value in [*settings.items(), *((parse_path(p), v) for p, v in given.items())]:
        set_path(probe, list(parts), copy.deepcopy(value))
    validate_data(probe, file=display)  # a bad value: named as if written in the file
    return settings, given
