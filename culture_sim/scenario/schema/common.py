"""What every block of the scenario schema shares: strict models, lengths and agent ids.

:class:`Strict` models forbid unknown keys and convert nothing (a string is not a number).
"""

from __future__ import annotations

from typing import Annotated

from pydantic import (
    AfterValidator,
    BaseModel,
    ConfigDict,
    Field,
)

from ..limits import MAX_MAGNITUDE

__all__ = [
    "Strict",
    "AgentId",
    "Length",
    "Lengths",
    "agent_id_problem",
    "MAX_BEHAVIOUR_CHARS",
    "FORMULA_STARTS",
]

#: Longest behaviour string accepted (the notation is compact: the paper's are < 40 chars).
MAX_BEHAVIOUR_CHARS = 10_000

Length = Annotated[float, Field(gt=0, le=MAX_MAGNITUDE, allow_inf_nan=False)]
Lengths = Annotated[list[Length], Field(min_length=1, max_length=64)]
#: First characters a spreadsheet takes for a formula (OWASP's list for CSV injection).
FORMULA_STARTS = ("=", "+", "-", "@")


def agent_id_problem(name: str) -> str | None:
    """What makes ``name`` unfit as an agent id, or ``None``.

    Ids are written raw into the CSV tables: one that a spreadsheet would run as a formula
    (starting with ``=``, ``+``, ``-`` or ``@``), or holding a control character (NUL, tab,
    CR...) or white space, is refused rather than altered.
    """
    if name.startswith(FORMULA_STARTS):
        return (
            "an agent id that does not start with =, +, - or @ (a spreadsheet would run "
            "it as a formula)"
        )
    if any(c.isspace() or ord(c) < 32 or ord(c) == 127 for c in name):
        return "an agent id without white space or control characters (NUL, tab, CR...)"
    return None


def _agent_id(name: str) -> str:
    problem = agent_id_problem(name)
    if problem:
        raise ValueError(problem)
    return name


AgentId = Annotated[str, Field(min_length=1, max_length=200), AfterValidator(_agent_id)]


class Strict(BaseModel):
    """A block of the scenario: unknown keys refused, values not converted."""

    model_config = ConfigDict(extra="forbid", strict=True, validate_default=True)
