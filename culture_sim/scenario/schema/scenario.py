"""The scenario file: :class:`Scenario` and its JSON Schema (:func:`json_schema`).

Its blocks are the models of the sibling modules.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import (
    Field,
    PrivateAttr,
    field_validator,
    model_validator,
)

from .agents import AgentEntry, Population
from .common import Strict
from .graphs import GRAPH_KINDS, ChainGraph, Graph
from .learning import AliceBlock, Learner, TransmissionBlock, TurnoverBlock
from .study import DesignBlock, InferenceBlock, MeasuresBlock, OutputBlock

#: Tags pydantic inserts in error locations for the unions above (dropped from field paths).
UNION_TAGS = frozenset({"~rule", "~changes", "~range", "~values"} | {f"~{k}" for k in GRAPH_KINDS})


# --- the scenario -----------------------------------------------------------------------------
class Scenario(Strict):
    """A scenario file."""

    name: str = Field(..., pattern=r"^[A-Za-z0-9_.-]+$", max_length=100)
    description: str = ""
    seed: int = Field(0, ge=0, description="master seed (replicate seeds via SeedSequence)")
    replicates: int = Field(1, ge=1, le=100_000)
    exposures: int = Field(
        10, ge=1, le=100_000, description="learning exposures (per generation if generational)"
    )
    protocol: Literal["concurrent", "generational"] = "concurrent"
    ticks_per_exposure: int = Field(
        72, ge=1, le=1_000_000, description="only where no demonstrator fixes it"
    )
    step: int = Field(10, ge=1, le=180, description="joint angle step, degrees (divides 360)")
    engine: Literal["auto", "fast", "reference"] = "auto"
    max_period: int = Field(
        1, ge=1, le=1000, description="longest period counted as a stable behaviour"
    )
    agents: list[AgentEntry] | None = Field(None, min_length=1)
    population: Population | None = None
    graph: Graph = Field(ChainGraph())
    alice: AliceBlock = Field(AliceBlock())
    transmission: TransmissionBlock = Field(TransmissionBlock())
    learner: Learner = Field(
        "alice",
        description="how learners learn: alice, or ideal (perform exactly what they attend to)",
    )
    turnover: TurnoverBlock | None = None
    sweep: dict[str, Annotated[list[Any], Field(min_length=1)]] = Field(
        {}, description="dotted path -> values; the full grid is run"
    )
    design: DesignBlock | None = Field(
        None, description="design points over parameter ranges (crossed with the sweep grid)"
    )
    output: OutputBlock = Field(OutputBlock())
    measures: MeasuresBlock = Field(MeasuresBlock())
    inference: InferenceBlock | None = Field(
        None, description="parameters to fit to observed data (culture-sim infer)"
    )
    isolated_imitators: Literal["refuse", "drop"] = Field(
        "refuse",
        description="imitators that observe nobody: refuse the scenario, or drop them "
        "(and, in turn, those left observing nobody)",
    )

    # Where the scenario came from (set_origin), and what is derived from it (derived).
    _source: str | None = PrivateAttr(None)
    _sha256: str | None = PrivateAttr(None)
    _raw: dict | None = PrivateAttr(None)
    _file: str | None = PrivateAttr(None)  # as its errors name it
    _derived: dict = PrivateAttr(default_factory=dict)

    @field_validator("step")
    @classmethod
    def _step_divides_360(cls, step: int) -> int:
        if 360 % step:
            raise ValueError("a divisor of 360 (the joint angle step, in degrees)")
        return step

    @model_validator(mode="after")
    def _agents_or_population(self):
        if (self.agents is None) == (self.population is None):
            raise ValueError("either agents (a list) or population (a mapping), not both")
        if (
            self.population is not None
            and self.population.size is None
            and self.graph.kind != "file"
        ):
            raise ValueError("population.size is needed unless the graph is a file")
        return self

    def set_origin(
        self,
        source: str | None,
        sha256: str | None = None,
        raw: dict | None = None,
        file: str | None = None,
    ) -> None:
        """Record where the scenario came from (:func:`~culture_sim.scenario.load_scenario`).

        Args:
            source: The file's absolute path (graph files are found beside it).
            sha256: The hash of the file's bytes.
            raw: The file's content as read, before defaults and validation.
            file: The file as its errors name it.
        """
        self._source, self._sha256, self._raw, self._file = source, sha256, raw, file

    @property
    def source(self) -> str | None:
        """The scenario file's path (``None`` when built from a mapping)."""
        return self._source

    @property
    def sha256(self) -> str | None:
        """sha256 of the scenario file's bytes."""
        return self._sha256

    @property
    def raw(self) -> dict | None:
        """The scenario file's content as read, before defaults (``None``: not from a file)."""
        return self._raw

    @property
    def file(self) -> str | None:
        """The scenario file as its errors name it (``None``: not loaded from a file)."""
        return self._file

    def derived(self, name: str, key: str):
        """What was derived from this scenario under ``name`` (its runs, its design), or ``None``.

        ``key`` is the content it was derived from (``None`` also when the scenario's content
        changed since). Copies of a scenario (``model_copy``) keep what it derived.
        """
        kept = self._derived.get(name)
        return kept[1] if kept is not None and kept[0] == key else None

    def keep_derived(self, name: str, key: str, value) -> None:
        """Keep ``value``, derived from this scenario's content ``key``, for :meth:`derived`."""
        self._derived = {**self._derived, name: (key, value)}  # copies keep their own

    @property
    def sweep_paths(self) -> list[str]:
        """The swept dotted paths, in the scenario's order (the extra CSV columns)."""
        return list(self.sweep)

    def resolved(self) -> dict:
        """The content with every default filled in, as plain data."""
        return self.model_dump(mode="json")


def json_schema() -> dict:
    """The JSON Schema of scenario files."""
    schema = Scenario.model_json_schema()
    schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    schema["title"] = "culture_sim scenario"
    return schema
