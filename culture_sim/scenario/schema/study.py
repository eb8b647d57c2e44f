"""What a study of a scenario records and fits: ``measures``, ``output``, ``design``, ``inference``.

The thresholds of the measures, the tables written, the design of the points and the block that
``culture-sim infer`` fits.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import (
    Discriminator,
    Field,
    Tag,
    model_validator,
)

from .common import Strict


class MeasuresBlock(Strict):
    """Thresholds of the diffusion and agreement measures (``docs/measures.md``)."""

    acquired_identity: float = Field(
        0.95,
        ge=0,
        le=1,
        allow_inf_nan=False,
        description="share of equal ticks (best cyclic shift) at which an imitator of a "
        "demonstrator's joint count performs its tradition",
    )
    acquired_disparity: float = Field(
        0.1,
        ge=0,
        le=1,
        allow_inf_nan=False,
        description="largest shape disparity at which an imitator of another joint count "
        "performs a demonstrator's tradition",
    )
    stable_for: int = Field(
        3,
        ge=1,
        le=100_000,
        description="exposures a behaviour must stay periodic (stable_tick) and an agreement "
        "must last (consensus_tick)",
    )


# --- inference --------------------------------------------------------------------------------
PRIOR_KINDS = ("uniform", "loguniform", "normal")


class Prior(Strict):
    """The prior of one inferred parameter, on ``[low, high]``.

    ``uniform`` and ``loguniform`` (uniform in ``log``; ``low > 0``) over the range;
    ``normal`` with ``mean`` and ``sd``, truncated to the range.
    """

    prior: Literal["uniform", "loguniform", "normal"] = Field(
        "uniform", description="uniform | loguniform | normal (truncated to [low, high])"
    )
    low: int | float = Field(..., allow_inf_nan=False)
    high: int | float = Field(..., allow_inf_nan=False)
    mean: float | None = Field(None, allow_inf_nan=False, description="normal: its mean")
    sd: float | None = Field(None, gt=0, allow_inf_nan=False, description="normal: its sd")

    @model_validator(mode="after")
    def _consistent(self):
        if not self.low < self.high:
            raise ValueError(f"low < high (got low {self.low}, high {self.high})")
        if self.prior == "loguniform" and self.low <= 0:
            raise ValueError(f"low > 0 for a loguniform prior (got low {self.low})")
        if (self.prior == "normal") != (self.mean is not None and self.sd is not None):
            raise ValueError("mean and sd for a normal prior (and only for it)")
        return self


class CurveStatistic(Strict):
    """A per-exposure statistic: a tradition's ``share`` of ``diffusion.csv`` at each exposure."""

    curve: Literal["diffusion.share", "diffusion.adopters"] = Field(
        ..., description="diffusion.share | diffusion.adopters (per exposure)"
    )
    tradition: str | int = Field(..., description="the tradition label (a demonstrator's id)")


class InferenceBlock(Strict):
    """Fit parameters to observed data by ABC-SMC (``culture-sim infer``).

    The observed statistics are the means over the observed folder's runs (or the rows of a
    CSV); a particle's are the means over its ``replicates`` runs.
    """

    observed: str = Field(
        ...,
        min_length=1,
        description="a results folder (relative to the scenario file), or a CSV with the "
        "statistics' columns",
    )
    parameters: Annotated[dict[str, Prior], Field(min_length=1)] = Field(
        ..., description="dotted path -> prior"
    )
    statistics: Annotated[list[str | CurveStatistic], Field(min_length=1)] = Field(
        ..., description="runs.csv measures, or {curve: diffusion.share, tradition: label}"
    )
    distance: Literal["standardised", "adaptive", "euclidean"] = Field(
        "standardised",
        description="standardised: euclidean on statistics scaled by their sd over a prior "
        "sample; adaptive: rescaled at each generation; euclidean: unscaled",
    )
    populations: int = Field(8, ge=1, le=1000, description="ABC-SMC generations (at most)")
    particles: int = Field(200, ge=2, le=1_000_000, description="accepted particles per generation")
    replicates: int = Field(1, ge=1, le=10_000, description="runs per particle, averaged")
    final_epsilon: float | None = Field(
        None, gt=0, allow_inf_nan=False, description="stop once epsilon is this small"
    )
    max_runs: int | None = Field(
        None, ge=1, description="stop once this many runs are used (a budget)"
    )


class OutputBlock(Strict):
    """What the run writes besides exposures.csv and runs.csv."""

    ticks: bool = Field(False, description="also write ticks.csv (one row per agent x tick)")
    figures: bool = Field(True, description="draw figures/ at the end of the run")
    figure_arms: int = Field(
        1000,
        ge=1,
        description="figures of a larger population are drawn from a random sample of this "
        "many arms (demonstrators always in it), so that they cost the same at any size",
    )
    figure_seed: int = Field(0, ge=0, description="seed of that sample")
    format: Literal["csv", "parquet"] = Field(
        "csv", description="csv, or parquet (the same tables; needs the [parquet] extra)"
    )


# --- designs ----------------------------------------------------------------------------------
class RangeParameter(Strict):
    """A numeric parameter drawn from ``[low, high]`` (integers for integer fields)."""

    low: int | float = Field(..., allow_inf_nan=False)
    high: int | float = Field(..., allow_inf_nan=False)

    @model_validator(mode="after")
    def _ordered(self):
        if not self.low < self.high:
            raise ValueError(f"low < high (got low {self.low}, high {self.high})")
        return self


class ValuesParameter(Strict):
    """A categorical parameter: one of ``values`` (bools, names, mappings, lists...)."""

    values: Annotated[list[Any], Field(min_length=1)]


def _parameter_tag(v: Any) -> str | None:
    if isinstance(v, dict):
        return "~values" if "values" in v else "~range"
    if isinstance(v, (RangeParameter, ValuesParameter)):
        return "~values" if isinstance(v, ValuesParameter) else "~range"
    return None


DesignParameter = Annotated[
    Annotated[RangeParameter, Tag("~range")] | Annotated[ValuesParameter, Tag("~values")],
    Discriminator(
        _parameter_tag,
        custom_error_type="design_parameter",
        custom_error_message="expected {low, high} or {values: [...]}",
    ),
]
DESIGN_KINDS = ("grid", "lhs", "sobol", "halton", "random", "morris")


class DesignBlock(Strict):
    """Design points drawn over parameter ranges, instead of (or crossed with) a full grid.

    ``samples`` is the number of points of ``lhs``, ``halton`` and ``random``; the base sample
    ``N`` of ``sobol`` (``N (D + 2)`` points for ``D`` parameters; a power of 2); the number of
    trajectories of ``morris`` (``samples (D + 1)`` points); and the number of values of each
    float range of ``grid``.
    """

    kind: Literal["grid", "lhs", "sobol", "halton", "random", "morris"] = Field(
        "lhs", description="grid | lhs | sobol | halton | random | morris"
    )
    samples: int = Field(..., ge=2, le=1_000_000)
    parameters: Annotated[dict[str, DesignParameter], Field(min_length=1)]
    levels: int = Field(4, ge=2, le=100, description="morris: grid levels of each parameter")
