"""The learning blocks of a scenario: ``alice``, ``transmission`` and ``turnover``.

``alice`` (and its per-agent overrides) is how an arm learns, ``transmission`` whom an imitator
attends to, ``turnover`` which arms are replaced as the run goes.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import (
    Field,
    field_validator,
    model_validator,
)

from ...alice.settings import Granularity
from ...rabit.correspondence import Correspondence
from ..limits import MAX_MAGNITUDE
from .common import Strict


# --- ALICE settings ------------------------------------------------------------------------
class MetricBlock(Strict):
    """Weights of the action, state and effect metrics (normalised to sum 1 by the model).

    A weight not given is 0 (``{state: 1}`` is the state metric alone); without a ``metric``
    block the default is the action metric, ``{action: 1}``.
    """

    action: float = Field(0.0, ge=0, le=MAX_MAGNITUDE, allow_inf_nan=False)
    state: float = Field(0.0, ge=0, le=MAX_MAGNITUDE, allow_inf_nan=False)
    effect: float = Field(0.0, ge=0, le=MAX_MAGNITUDE, allow_inf_nan=False)

    @model_validator(mode="after")
    def _not_all_zero(self):
        if self.action + self.state + self.effect <= 0:
            raise ValueError("at least one metric weight > 0")
        return self


def _check_beyond(name: str, value):
    """Validate ``correspondence`` / ``granularity`` / ``history`` with the ALICE parsers."""
    if value is None:
        return value
    if name == "history":
        if isinstance(value, bool) or not isinstance(value, int) or value < 0:
            raise ValueError("an integer >= 0 (0 = no history mechanism)")
        if value > 1000:
            raise ValueError("a history of at most 1000 actions")
        return value
    try:
        parsed = (Correspondence if name == "correspondence" else Granularity).of(value)
    except (TypeError, ValueError) as e:
        text = str(e)
        if not isinstance(value, dict | list):  # the loader names a scalar it was given
            text = text.rsplit(", got ", 1)[0]
        raise ValueError(text) from None
    if name == "granularity" and max(parsed.model, parsed.imitator) > 1000:
        raise ValueError("a granularity of at most 1000 actions")
    return value


_BEYOND_DOC = {
    "correspondence": "which model joints each imitator joint is compared with: clamp | "
    "proportional | mirror | one_to_one | one_to_many | many_to_one | {partial: [joints]} | "
    "{matrix: [[...]]} (imitator joints x model joints, weights >= 0)",
    "history": "history mechanism: also score candidates on the last h executed actions "
    "plus the candidate against the model's last h + 1 percepts (0 = off); with a granularity, "
    "the last h sequences and segments",
    "granularity": "model actions per key and imitator actions per answer: k or "
    "{model: k, imitator: k', match: path | end}",
}


class AliceBlock(Strict):
    """Settings of every imitator (``alice:``); an agent's own ``alice:`` overrides keys."""

    metric: MetricBlock = Field(
        MetricBlock(action=1.0), description="weights of the action / state / effect metrics"
    )
    looseness: float = Field(
        0.1,
        ge=0,
        le=1,
        description="loose matching threshold tau "
        "(0 = exact matching; the paper's 10 % margin is 0.1)",
    )
    proprioception: bool = Field(False, description="keys also hold the imitator's own state")
    synchronize: bool = Field(True, description="reset to the initial pose at each exposure")
    proposals: int = Field(1, ge=1, le=1000, description="actions proposed per tick")
    generator: str = Field(
        "random", description="generating mechanism: random | exhaustive | a registered name"
    )
    correspondence: Any = Field("clamp", description=_BEYOND_DOC["correspondence"])
    history: Any = Field(0, description=_BEYOND_DOC["history"])
    granularity: Any = Field(1, description=_BEYOND_DOC["granularity"])

    @field_validator("correspondence", "history", "granularity")
    @classmethod
    def _beyond(cls, v, info):
        return _check_beyond(info.field_name, v)


class AliceOverride(Strict):
    """Per-agent ALICE settings over the scenario's ``alice:``.

    Keys given here replace the scenario's values (``metric`` as a whole); ``null`` keeps
    the scenario's value.
    """

    metric: MetricBlock | None = None
    looseness: float | None = Field(None, ge=0, le=1)
    proprioception: bool | None = None
    synchronize: bool | None = None
    proposals: int | None = Field(None, ge=1, le=1000)
    generator: str | None = None
    correspondence: Any = Field(None, description=_BEYOND_DOC["correspondence"])
    history: Any = Field(None, description=_BEYOND_DOC["history"])
    granularity: Any = Field(None, description=_BEYOND_DOC["granularity"])

    @field_validator("correspondence", "history", "granularity")
    @classmethod
    def _beyond(cls, v, info):
        return _check_beyond(info.field_name, v)


# --- transmission and turnover ---------------------------------------------------------------
Choice = Literal["weight", "uniform", "conformist", "prestige", "success", "payoff"]
Naive = Literal["count", "ignore"]
Payoff = Annotated[float, Field(gt=0, le=MAX_MAGNITUDE, allow_inf_nan=False)]
Learner = Literal["alice", "ideal"]

#: What each model choice rule does (``transmission.choice``; the schema and its errors say it).
CHOICES = {
    "weight": "by edge weight, the default",
    "uniform": "every in-neighbour alike",
    "conformist": "a class of the in-neighbours' behaviours by count^conformity",
    "prestige": "by prestige^prestige_exponent",
    "success": "by exp(-selectivity * error): the model with the smallest imitation error in "
    "its last exposure, not the one with the highest payoff (that is payoff)",
    "payoff": "by the payoff of the model's tradition (payoffs, default_payoff)",
}


def _check_choice(value):
    """``value`` if it names a choice rule, else what the rules are."""
    if value is None or (isinstance(value, str) and value in CHOICES):
        return value
    raise ValueError("one of " + "; ".join(f"{k} ({text})" for k, text in CHOICES.items()))


class TransmissionBlock(Strict):
    """Whom every imitator attends to, and how faithfully it copies (``transmission:``)."""

    choice: Choice = Field(
        "weight",
        description="model choice: " + " | ".join(f"{k} ({text})" for k, text in CHOICES.items()),
    )
    conformity: float = Field(
        1.0,
        gt=0,
        allow_inf_nan=False,
        description="conformist exponent D: P(class) ~ count^D (1 unbiased, > 1 conformist)",
    )
    prestige: str = Field(
        "in_degree",
        min_length=1,
        description="in_degree, or the name of a numeric node attribute of a GraphML file",
    )
    prestige_exponent: float = Field(1.0, allow_inf_nan=False)
    selectivity: float = Field(
        1.0,
        ge=0,
        allow_inf_nan=False,
        description="success: P(model) ~ weight * exp(-selectivity * model's last error)",
    )
    noise: float = Field(
        0.0,
        ge=0,
        le=1,
        description="copy noise: per tick, probability that one joint of the executed "
        "action is redrawn",
    )
    payoffs: dict[str, Payoff] = Field(
        {}, description="payoff: P(model) ~ weight * payoff of its tradition, by label"
    )
    default_payoff: Payoff = Field(1.0, description="payoff of the traditions not listed")
    naive: Naive = Field(
        "count",
        description="conformist and payoff: arms that have not performed yet form one class "
        "(count) or none (ignore)",
    )

    _choice = field_validator("choice", mode="before")(_check_choice)


class TransmissionOverride(Strict):
    """Per-population or per-agent transmission settings over the scenario's.

    ``null`` keeps the scenario's value.
    """

    choice: Choice | None = None
    conformity: float | None = Field(None, gt=0, allow_inf_nan=False)
    prestige: str | None = Field(None, min_length=1)
    prestige_exponent: float | None = Field(None, allow_inf_nan=False)
    selectivity: float | None = Field(None, ge=0, allow_inf_nan=False)
    noise: float | None = Field(None, ge=0, le=1)
    payoffs: dict[str, Payoff] | None = None
    default_payoff: Payoff | None = None
    naive: Naive | None = None

    _choice = field_validator("choice", mode="before")(_check_choice)


class TurnoverBlock(Strict):
    """Naive learners replace imitators every ``every`` exposures (``turnover:``)."""

    every: int = Field(..., ge=1, description="exposures between replacements")
    fraction: float | None = Field(
        None, gt=0, le=1, allow_inf_nan=False, description="share of the imitators replaced"
    )
    count: int | None = Field(None, ge=1, description="or how many are replaced")
    who: Literal["oldest", "random"] = "oldest"
    embodiment: Literal["same", "population"] = Field(
        "same",
        description="a newcomer keeps the node's embodiment (same) or draws one from the "
        "population's embodiments (population)",
    )

    @model_validator(mode="after")
    def _fraction_or_count(self):
        if (self.fraction is None) == (self.count is None):
            raise ValueError("exactly one of fraction and count")
        return self
