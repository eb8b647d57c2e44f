"""The scenario file, as pydantic v2 models (every key, its type and its default).

Every model forbids unknown keys. ``culture-sim schema`` prints :func:`json_schema`, the JSON
Schema generated from these models, for editors. Structural checks that need more than one
field (behaviours against their arm, edges against the agent ids, the protocol against the
graph) are in :mod:`culture_sim.scenario.parts`, run by :func:`~culture_sim.scenario.load_scenario`
before anything runs.

Examples:
    >>> s = Scenario.model_validate({"name": "x", "agents": [
    ...     {"id": "m", "lengths": [20, 20, 20], "behaviour": "paper.c"},
    ...     {"id": "i", "lengths": [20, 20, 20]}]})
    >>> s.graph.kind, s.alice.looseness, s.replicates
    ('chain', 0.1, 1)
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import (
    AfterValidator,
    BaseModel,
    ConfigDict,
    Discriminator,
    Field,
    PrivateAttr,
    Tag,
    field_validator,
    model_validator,
)

from ..alice.settings import Granularity
from ..rabit.correspondence import Correspondence
from .limits import MAX_MAGNITUDE

__all__ = [
    "Scenario",
    "AgentEntry",
    "AliceBlock",
    "AliceOverride",
    "MetricBlock",
    "ScheduleRule",
    "ScheduleChange",
    "Population",
    "Embodiment",
    "Demonstrator",
    "OutputBlock",
    "TransmissionBlock",
    "TransmissionOverride",
    "TurnoverBlock",
    "DesignBlock",
    "RangeParameter",
    "ValuesParameter",
    "MeasuresBlock",
    "InferenceBlock",
    "Prior",
    "CurveStatistic",
    "ChainGraph",
    "RingGraph",
    "StarGraph",
    "CompleteGraph",
    "EdgesGraph",
    "GeneratorGraph",
    "FileGraph",
    "json_schema",
    "UNION_TAGS",
    "MAX_BEHAVIOUR_CHARS",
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


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, validate_default=True)


# --- ALICE settings ------------------------------------------------------------------------
class MetricBlock(_Strict):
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


class AliceBlock(_Strict):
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


class AliceOverride(_Strict):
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


class TransmissionBlock(_Strict):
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


class TransmissionOverride(_Strict):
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


class TurnoverBlock(_Strict):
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


# --- embodiment schedules --------------------------------------------------------------------
class ScheduleRule(_Strict):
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


class ScheduleChange(_Strict):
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
class AgentEntry(_Strict):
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


class Embodiment(_Strict):
    """A share of the population with these segment lengths."""

    lengths: Lengths
    share: float = Field(1.0, gt=0, le=MAX_MAGNITUDE, allow_inf_nan=False)


class Demonstrator(_Strict):
    """Node ``node`` of the population performs ``behaviour``.

    ``node`` is the node's number (0-based; on a graph file with named nodes, its position in
    the file's order) or, on a graph file, the node's name.
    """

    node: Annotated[int, Field(ge=0)] | AgentId
    behaviour: str = Field(..., max_length=MAX_BEHAVIOUR_CHARS)
    lengths: Lengths | None = Field(None, description="default: the node's embodiment")


class Population(_Strict):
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


# --- graphs -----------------------------------------------------------------------------------
class ChainGraph(_Strict):
    """Each agent observes the previous one, in the order listed."""

    kind: Literal["chain"] = "chain"


class RingGraph(_Strict):
    """Each agent observes the one before it; the first observes the last."""

    kind: Literal["ring"] = "ring"


class StarGraph(_Strict):
    """Every other agent observes the centre (``mutual``: the centre observes them too)."""

    kind: Literal["star"] = "star"
    center: str | None = Field(None, description="agent id; default the first agent")
    mutual: bool = False


class CompleteGraph(_Strict):
    """Every agent observes every other."""

    kind: Literal["complete"] = "complete"


Edge = Annotated[list[Any], Field(min_length=2, max_length=3)]


class EdgesGraph(_Strict):
    """Explicit edges ``[u, v]`` or ``[u, v, weight]``: v observes u."""

    kind: Literal["edges"] = "edges"
    edges: Annotated[list[Edge], Field(min_length=1)]
    undirected: bool = Field(False, description="each edge also the other way")


class GeneratorGraph(_Strict):
    """A networkx generator from the allow-list, called with ``n`` = the number of agents.

    Undirected edges mean mutual observation. Random generators get ``seed`` (default:
    derived from the run's seed, so replicates differ).
    """

    kind: Literal["generator"] = "generator"
    name: str
    params: dict[str, Any] = Field({})
    seed: int | None = None
    undirected: bool = Field(
        False, description="a directed generator's edges both ways (mutual observation)"
    )


class FileGraph(_Strict):
    """A GraphML or edge-list file (relative to the scenario file); ``u -> v`` = v observes u.

    Edge lists hold ``u v`` or ``u v weight`` per line (``#`` comments); node names are agent
    ids. GraphML keeps its own directedness; undirected means mutual observation.
    """

    kind: Literal["file"] = "file"
    path: str
    format: Literal["auto", "graphml", "edgelist"] = "auto"
    undirected: bool = Field(False, description="edge lists only: edges both ways")


GRAPH_KINDS = ("chain", "ring", "star", "complete", "edges", "generator", "file")


def _graph_tag(v: Any) -> str | None:
    kind = v.get("kind", "chain") if isinstance(v, dict) else getattr(v, "kind", None)
    return f"~{kind}" if kind in GRAPH_KINDS else None


Graph = Annotated[
    Annotated[ChainGraph, Tag("~chain")]
    | Annotated[RingGraph, Tag("~ring")]
    | Annotated[StarGraph, Tag("~star")]
    | Annotated[CompleteGraph, Tag("~complete")]
    | Annotated[EdgesGraph, Tag("~edges")]
    | Annotated[GeneratorGraph, Tag("~generator")]
    | Annotated[FileGraph, Tag("~file")],
    Discriminator(
        _graph_tag,
        custom_error_type="graph_kind",
        custom_error_message="expected a mapping whose kind is one of " + ", ".join(GRAPH_KINDS),
    ),
]

#: Tags pydantic inserts in error locations for the unions above (dropped from field paths).
UNION_TAGS = frozenset({"~rule", "~changes", "~range", "~values"} | {f"~{k}" for k in GRAPH_KINDS})


class MeasuresBlock(_Strict):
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


class Prior(_Strict):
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


class CurveStatistic(_Strict):
    """A per-exposure statistic: a tradition's ``share`` of ``diffusion.csv`` at each exposure."""

    curve: Literal["diffusion.share", "diffusion.adopters"] = Field(
        ..., description="diffusion.share | diffusion.adopters (per exposure)"
    )
    tradition: str | int = Field(..., description="the tradition label (a demonstrator's id)")


class InferenceBlock(_Strict):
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


class OutputBlock(_Strict):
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
class RangeParameter(_Strict):
    """A numeric parameter drawn from ``[low, high]`` (integers for integer fields)."""

    low: int | float = Field(..., allow_inf_nan=False)
    high: int | float = Field(..., allow_inf_nan=False)

    @model_validator(mode="after")
    def _ordered(self):
        if not self.low < self.high:
            raise ValueError(f"low < high (got low {self.low}, high {self.high})")
        return self


class ValuesParameter(_Strict):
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


class DesignBlock(_Strict):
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


# --- the scenario -----------------------------------------------------------------------------
class Scenario(_Strict):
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
