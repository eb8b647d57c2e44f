"""The agents of a scenario: listed ``agents``, or a ``population``; embodiment schedules.

A ``population`` lays embodiments on the graph's nodes and places its demonstrators.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import (
    Discriminator,
    Field,
    Tag,
    field_validator,
)

from ..limits import MAX_MAGNITUDE
from .common import MAX_BEHAVIOUR_CHARS, AgentId, Lengths, Strict
from .learning import AliceOverride, Learner, TransmissionOverride


# --- embodiment schedules --------------------------------------------------------------------
class ScheduleRule(Strict):
    """A rule changing every segment length by ``add`` every ``every`` exposures.

    Changes start after ``start`` exposures (``add`` < 0 shrinks) and stop when the lengths
    reach ``until``; then optionally a second rule (``then``) starts from there, e.g. shrink
    to ``[10,10,10]`` then regrow to ``[20,20,20]``.
    """

    every: int = Field(..., ge=1)
    add: float = Field(..., ge=-MAX_MAGNITUDE, le=MAX_MAGNITUDE, allow_inf_nan=False)
    until: Lengths | None = None
    start: int = Field(0, ge=0)
    then: ScheduleRule | None = None


class ScheduleChange(Strict):
    """From learning exposure ``exposure`` (0-based) on, the arm has ``lengths``."""

    exposure: int = Field(..., ge=0)
    lengths: Lengths


def _schedule_tag(v: Any) -> str | None:
    if isinstance(v, list):
        return "~changes"
    if isinstance(v, dict) or isinstance(v, ScheduleRule):
        return "~rule"
    return None


Schedule = Annotated[
    Annotated[ScheduleRule, Tag("~rule")] | Annotated[list[ScheduleChange], Tag("~changes")],
    Discriminator(
        _schedule_tag,
        custom_error_type="schedule",
        custom_error_message="expected a rule {every, add, until, start, then} or a "
        "list of {exposure, lengths}",
    ),
]


# --- agents and populations ------------------------------------------------------------------
class AgentEntry(Strict):
    """One arm. With a ``behaviour`` it is a demonstrator, else an ALICE imitator."""

    id: AgentId
    lengths: Lengths
    behaviour: str | None = Field(
        None,
        max_length=MAX_BEHAVIOUR_CHARS,
        description="the paper's notation or paper.a .. paper.d, paper.fig12",
    )
    alice: AliceOverride | None = None
    embodiment_schedule: Schedule | None = None
    transmission: TransmissionOverride | None = None
    learner: Learner | None = Field(None, description="alice | ideal (default: the scenario's)")
    initial: str | None = Field(
        None,
        max_length=MAX_BEHAVIOUR_CHARS,
        description="the learner's behaviour before its first exposure (an ALICE learner "
        "also starts knowing it)",
    )


class Embodiment(Strict):
    """A share of the population with these segment lengths."""

    lengths: Lengths
    share: float = Field(1.0, gt=0, le=MAX_MAGNITUDE, allow_inf_nan=False)


class Demonstrator(Strict):
    """Node ``node`` of the population performs ``behaviour``.

    ``node`` is the node's number (0-based; on a graph file with named nodes, its position in
    the file's order) or, on a graph file, the node's name.
    """

    node: Annotated[int, Field(ge=0)] | AgentId
    behaviour: str = Field(..., max_length=MAX_BEHAVIOUR_CHARS)
    lengths: Lengths | None = Field(None, description="default: the node's embodiment")


class Population(Strict):
    """A generated population: agents ``"0"`` .. ``"size-1"`` (their graph node numbers).

    On a graph file whose nodes are not ``0 .. n-1``, the file's nodes become the agents, in
    file order, with their names as ids; ``size`` may then be left out (it must match).
    """

    size: int | None = Field(None, ge=1, le=1_000_000)
    embodiments: Annotated[list[Embodiment], Field(min_length=1)]
    demonstrators: list[Demonstrator] = Field([])
    assign: Literal["random", "blocks", "alternate"] = Field(
        "random",
        description="how embodiments are laid on nodes: random (shuffled per run), "
        "blocks (in the order listed) or alternate (round robin)",
    )
    alice: AliceOverride | None = Field(
        None, description="ALICE settings of the population's imitators (over the scenario's alice)"
    )
    transmission: TransmissionOverride | None = Field(
        None, description="transmission settings of the population's imitators"
    )
    learner: Learner | None = Field(None, description="alice | ideal (default: the scenario's)")
    initial: dict[str, Annotated[float, Field(gt=0, le=1, allow_inf_nan=False)]] | None = Field(
        None,
        description="behaviour -> share of the learners performing it before their first "
        "exposure (ALICE learners also start knowing it; shares sum to at most 1, the rest "
        "start outstretched)",
    )

    @field_validator("initial")
    @classmethod
    def _shares_at_most_one(cls, v):
        if v is not None:
            if not v:
                raise ValueError("at least one behaviour (or no initial)")
            if sum(v.values()) > 1 + 1e-9:
                raise ValueError(f"shares summing to at most 1, got {sum(v.values()):g}")
        return v
