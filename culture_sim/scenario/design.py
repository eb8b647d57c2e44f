"""Designs: the points a ``design:`` block asks for, drawn reproducibly from the master seed.

A design draws ``n`` points in the unit cube ``[0, 1)^D`` (one column per parameter) and maps
each column onto its parameter: a float range ``{low, high}`` linearly, an integer range onto
``low .. high`` in equal strata, a categorical ``{values: [...]}`` onto its values in equal
strata. So a Latin hypercube keeps its one-sample-per-stratum property on integers and
categories whenever the number of samples is a multiple of the number of choices.

Kinds: ``lhs`` (:class:`scipy.stats.qmc.LatinHypercube`), ``halton`` (scrambled
:class:`scipy.stats.qmc.Halton`), ``random`` (independent uniforms), ``sobol`` (Saltelli's
scheme through SALib, ``N (D + 2)`` points, for first-order and total Sobol indices), ``morris``
(SALib's trajectories, ``N (D + 1)`` points, for elementary effects) and ``grid`` (every
combination: the values, every integer of a range, ``samples`` evenly spaced floats).

The unit sample is seeded by the scenario's master seed (:func:`design_seed`), so the same
scenario always gives the same points. Run seeds (see :mod:`culture_sim.scenario.runs`) do not
depend on the drawn values: every point of a design sees the same random numbers in replicate
``r`` (common random numbers), so differences between points come from the parameters, not
from the draw, and a parameter the model ignores gets no sensitivity from noise.

The labels of the points (:func:`point_labels`, ...) are made in
:mod:`culture_sim.scenario.point_labels`, and importable from here.

Examples:
    >>> d = sample_design("lhs", [Parameter("x", low=0.0, high=1.0)], 4, seed=1)
    >>> sorted(int(p["x"] * 4) for p in d.points)
    [0, 1, 2, 3]
"""

from __future__ import annotations

import copy
import importlib
import itertools
import json
import math
import warnings
from dataclasses import dataclass, field

import numpy as np

from .errors import ScenarioError, format_path
from .paths import FROZEN_PATHS, check_path, leaf_types, parse_path, set_path
from .point_labels import (
    GENERATOR_NAMES,
    LABEL_SEPARATOR,
    NONE_TEXT,
    PointTexts,
    point_label,
    point_labels,
    point_texts,
    short_value,
)
from .validate import validate_data

__all__ = [
    "Parameter",
    "Design",
    "sample_design",
    "design_of",
    "checked_parameter",
    "design_size",
    "design_seed",
    "point_label",
    "point_labels",
    "point_texts",
    "PointTexts",
    "short_value",
    "GENERATOR_NAMES",
    "LABEL_SEPARATOR",
    "NONE_TEXT",
    "SENSITIVITY_KINDS",
    "INSTALL_SENSITIVITY",
]

#: Design kinds that need SALib (the ``[sensitivity]`` extra).
SENSITIVITY_KINDS = ("sobol", "morris")
INSTALL_SENSITIVITY = "pip install 'culture-sim[sensitivity]'"
#: Spawn key of the design's sampler under the master seed (run seeds use other keys).
_DESIGN_KEY = 0x64657369


@dataclass(frozen=True)
class Parameter:
    """One designed parameter.

    Attributes:
        name: The scenario's dotted path (or any name, outside scenarios).
        low: Lower end of a range.
        high: Upper end of a range (inclusive for integers).
        integer: The range holds integers.
        values: The choices of a categorical parameter (instead of a range).
    """

    name: str
    low: float | None = None
    high: float | None = None
    integer: bool = False
    values: tuple | None = None

    def value(self, u: float):
        """The parameter's value at ``u`` in ``[0, 1]`` (1 maps to the top of the range)."""
        if self.values is not None:
            return copy.deepcopy(self.values[min(int(u * len(self.values)), len(self.values) - 1)])
        if self.integer:
            span = int(self.high) - int(self.low) + 1
            return int(self.low) + min(int(np.floor(u * span)), span - 1)
        return float(self.low + u * (self.high - self.low))

    def grid_size(self, samples: int) -> int:
        """How many values :meth:`grid` gives, without making them."""
        if self.values is not None:
            return len(self.values)
        if self.integer:
            return max(0, int(self.high) - int(self.low) + 1)
        return int(samples)

    def grid(self, samples: int) -> list:
        """The values of a ``grid`` design."""
        if self.values is not None:
            return [copy.deepcopy(v) for v in self.values]
        if self.integer:
            return list(range(int(self.low), int(self.high) + 1))
        return [float(x) for x in np.linspace(self.low, self.high, samples)]


@dataclass
class Design:
    """The points of a design.

    Attributes:
        kind: The design kind.
        parameters: The designed parameters, in order.
        samples: The ``samples`` asked for.
        seed: The seed of the unit sample.
        levels: Morris grid levels.
        unit: The unit sample (points x parameters), ``None`` for ``grid``.
        points: One ``{name: value}`` per point, in design order.
    """

    kind: str
    parameters: tuple[Parameter, ...]
    samples: int
    seed: int
    levels: int = 4
    unit: np.ndarray | None = None
    points: list[dict] = field(default_factory=list)

    def problem(self) -> dict:
        """The SALib problem of the unit sample (every parameter on ``[0, 1]``)."""
        names = [p.name for p in self.parameters]
        return {"num_vars": len(names), "names": names, "bounds": [[0.0, 1.0]] * len(names)}


def salib(module: str, kind: str):
    try:
        return importlib.import_module(module)
    except ImportError:
        raise ScenarioError(
            "design.kind",
            f"SALib for a {kind} design, which is not installed: {INSTALL_SENSITIVITY}",
            repr(kind),
        ) from None


def _unit_sample(kind: str, d: int, samples: int, seed: int, levels: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    # scipy.stats is imported here, not at the top: it takes longer to import than
    # `culture-sim validate` takes to check a scenario without a design
    if kind == "lhs":
        from scipy.stats import qmc

        return qmc.LatinHypercube(d, rng=rng).random(samples)
    if kind == "halton":
        from scipy.stats import qmc

        return qmc.Halton(d, scramble=True, rng=rng).random(samples)
    if kind == "random":
        return rng.random((samples, d))
    problem = {"num_vars": d, "names": [f"x{k}" for k in range(d)], "bounds": [[0.0, 1.0]] * d}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # SALib's notes on sample sizes, checked here instead
        if kind == "sobol":
            sobol = salib("SALib.sample.sobol", kind)
            return sobol.sample(problem, samples, calc_second_order=False, seed=seed)
        if kind == "morris":
            morris = salib("SALib.sample.morris", kind)
            return morris.sample(problem, samples, num_levels=levels, seed=seed)
    raise ValueError(f"unknown design kind {kind!r}")


def design_size(kind: str, parameters, samples: int) -> int:
    """How many points :func:`sample_design` draws, from the parameters alone (none drawn).

    ``samples`` for ``lhs``, ``halton`` and ``random``; ``N (D + 2)`` for ``sobol`` (first
    order and total indices); ``N (D + 1)`` for ``morris``; the product of the parameters'
    numbers of values for ``grid``.
    """
    params = tuple(parameters)
    if kind == "grid":
        return math.prod(p.grid_size(samples) for p in params)
    if kind == "sobol":
        return int(samples) * (len(params) + 2)
    if kind == "morris":
        return int(samples) * (len(params) + 1)
    return int(samples)


def sample_design(kind: str, parameters, samples: int, seed: int, levels: int = 4) -> Design:
    """Draw a design over ``parameters`` (:class:`Parameter` s).

    Args:
        kind: ``grid``, ``lhs``, ``halton``, ``random``, ``sobol`` or ``morris``.
        parameters: The parameters, in column order.
        samples: See :class:`~culture_sim.scenario.schema.DesignBlock`.
        seed: Seed of the unit sample.
        levels: Morris grid levels.

    Raises:
        ScenarioError: ``sobol``/``morris`` without SALib installed (``design.kind``), or a
            ``sobol`` sample size that is not a power of 2 (``design.samples``).
    """
    params = tuple(parameters)
    design = Design(kind, params, int(samples), int(seed), int(levels))
    if kind == "grid":
        for values in itertools.product(*(p.grid(samples) for p in params)):
            design.points.append({p.name: v for p, v in zip(params, values, strict=True)})
        return design
    if kind == "sobol" and samples & (samples - 1):
        raise ScenarioError(
            "design.samples",
            "a power of 2 for a sobol design (Sobol' sequences are balanced at powers of 2)",
            str(samples),
        )
    unit = np.asarray(_unit_sample(kind, len(params), int(samples), int(seed), int(levels)))
    design.unit = unit
    design.points = [
        {p.name: p.value(float(u)) for p, u in zip(params, row, strict=True)} for row in unit
    ]
    return design


def design_seed(master: int) -> int:
    """The seed of a scenario's design sample, derived from its master seed."""
    ss = np.random.SeedSequence(int(master), spawn_key=(_DESIGN_KEY,))
    return int(ss.generate_state(1, dtype=np.uint32)[0])


# --- from a scenario ------------------------------------------------------------------------
def checked_parameter(
    scenario, path: str, block, where: tuple = ("design", "parameters")
) -> Parameter:
    """The :class:`Parameter` of ``block`` at the dotted ``path``, checked against the schema.

    Args:
        scenario: The scenario the parameter changes.
        path: The dotted path (``alice.looseness``).
        block: A range (``low``, ``high``) or ``values``.
        where: The field holding the parameters, for errors (``design.parameters``).

    Raises:
        ScenarioError: A path that does not exist, is swept or designed too, or is fixed per
            run; a value (or an end of the range) the field refuses; a range on a field that
            is not a number; a fractional end of an integer range.
    """
    at_field = format_path((*where, path))
    parts = _parameter_parts(scenario, path, at_field, where[0])
    raw = scenario.model_dump(mode="json")
    raw.pop("sweep", None)
    raw.pop("design", None)

    def check(value, at: str) -> None:
        data = copy.deepcopy(raw)
        try:
            set_path(data, parts, copy.deepcopy(value))
            validate_data(data)
        except ScenarioError as e:
            raise ScenarioError(
                at, f"{e.expected} (at {e.path or 'the top level'})", e.got
            ) from None

    if hasattr(block, "values"):
        for k, v in enumerate(block.values):
            check(v, f"{at_field}.values[{k}]")
        return Parameter(path, values=tuple(block.values))
    low, high, integer = _range_ends(block, parts, path, at_field)
    check(low, f"{at_field}.low")
    check(high, f"{at_field}.high")
    return Parameter(path, low=low, high=high, integer=integer)


def _parameter_parts(scenario, path: str, at_field: str, block: str) -> list:
    """The parts of a parameter's ``path``: one the schema has, not fixed, swept or drawn."""
    try:
        parts = parse_path(path)
    except ValueError as e:
        raise ScenarioError(at_field, str(e)) from None
    problem = check_path(parts, FROZEN_PATHS | {"design", block})
    if problem:
        raise ScenarioError(at_field, problem)
    if path in scenario.sweep:
        raise ScenarioError(at_field, "a path not also in sweep (it is swept there)", repr(path))
    if block != "design" and scenario.design is not None and path in scenario.design.parameters:
        raise ScenarioError(at_field, "a path not also in design (it is drawn there)", repr(path))
    return parts


def _range_ends(block, parts: list, path: str, at_field: str) -> tuple:
    """``(low, high, integer)`` of a range on the numeric field at ``parts``."""
    types = leaf_types(parts)
    numeric = types & {int, float}
    if bool in types or not numeric:
        raise ScenarioError(
            at_field,
            "{values: [...]} for a field that is not a number (ranges {low, high} are for numbers)",
        )
    integer = float not in types
    if integer:
        for end in ("low", "high"):
            v = getattr(block, end)
            if not float(v).is_integer():
                raise ScenarioError(
                    f"{at_field}.{end}", f"an integer ({path} is an integer field)", repr(v)
                )
    if integer:
        return int(block.low), int(block.high), True
    return float(block.low), float(block.high), False


def _parameters(scenario) -> list[Parameter]:
    """The checked parameters of a scenario's ``design:`` block."""
    return [checked_parameter(scenario, path, b) for path, b in scenario.design.parameters.items()]


def design_points(scenario) -> int:
    """How many points a scenario's design has, counted before any is drawn (:func:`design_size`).

    The run-count limit is checked with it, so that a design of 10^6 samples (or a grid of
    10^9 combinations) is refused before its points would fill the memory.
    """
    cached = _kept_design(scenario)
    if cached is not None:
        return len(cached.points)
    block = scenario.design
    return design_size(block.kind, _parameters(scenario), block.samples)


def design_of(scenario) -> Design:
    """The :class:`Design` of a scenario's ``design:`` block (checked; cached on it).

    Raises:
        ScenarioError: A parameter path that does not exist, is swept too or is fixed per run;
            a range the field refuses; a range on a field that is not a number; SALib missing.
    """
    block = scenario.design
    cached = _kept_design(scenario)
    if cached is not None:
        return cached
    params = _parameters(scenario)
    design = sample_design(
        block.kind, params, block.samples, design_seed(scenario.seed), block.levels
    )
    if hasattr(scenario, "keep_derived"):  # not a plain stand-in of a Scenario
        scenario.keep_derived("design", _design_key(scenario), design)
    return design


def _design_key(scenario) -> str:
    """The content a scenario's design is drawn from (its content and seed)."""
    content = [scenario.model_dump(mode="json"), scenario.seed]
    return json.dumps(content, sort_keys=True, default=str)


def _kept_design(scenario) -> Design | None:
    """The design already drawn for this scenario's content, if any."""
    if not hasattr(scenario, "derived"):  # a plain stand-in of a Scenario: nothing kept
        return None
    return scenario.derived("design", _design_key(scenario))
