"""The experimenter's choices for one ALICE imitator (kept apart from what it learns)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

from ..rabit.correspondence import Correspondence
from ..rabit.metrics import MetricWeights
from .generators import GENERATORS

__all__ = ["AliceSettings", "Granularity"]


@dataclass(frozen=True)
class Granularity:
    """How many model actions make one key, and how many imitator actions answer it.

    ``alice.granularity: k`` is ``Granularity(k, k, "path")``. ``match: path`` compares the
    model's segment with the imitator's sequence at aligned points along the way; ``end``
    compares the two end points only (Chessworld's end-point level).

    Examples:
        >>> Granularity.of(2)
        Granularity(model=2, imitator=2, match='path')
        >>> Granularity.of({"model": 1, "imitator": 2}).is_default
        False
    """

    model: int = 1
    imitator: int = 1
    match: str = "path"

    def __post_init__(self):
        for name in ("model", "imitator"):
            v = getattr(self, name)
            if isinstance(v, bool) or int(v) != v or v < 1:
                raise ValueError(f"an integer >= 1 for granularity {name}, got {v!r}")
        if self.match not in ("path", "end"):
            raise ValueError(f"granularity match 'path' or 'end', got {self.match!r}")

    @classmethod
    def of(cls, value) -> Granularity:
        """From a scenario value: an integer or ``{model, imitator, match}``."""
        if isinstance(value, Granularity):
            return value
        if value is None:
            return cls()
        if isinstance(value, dict):
            unknown = set(value) - {"model", "imitator", "match"}
            if unknown:
                raise ValueError(
                    f"unknown granularity keys {sorted(unknown)}; expected model, imitator, match"
                )
            k = value.get("model", 1)
            return cls(k, value.get("imitator", k), value.get("match", "path"))
        if isinstance(value, bool) or not isinstance(value, int):
            raise ValueError(
                f"an integer >= 1 or {{model, imitator, match}} for granularity, got {value!r}"
            )
        return cls(value, value)

    @property
    def is_default(self) -> bool:
        """One imitator action per model action (the paper's single level)."""
        return self.model == 1 and self.imitator == 1


@dataclass(frozen=True)
class AliceSettings:
    """Settings of an ALICE imitator.

    Args:
        metric: Weights of the action, state and effect aspects (normalised to sum 1).
        looseness: Loose perceptual matching threshold ``tau`` (0 = exact matching; the
            paper's "10 % margin of looseness" is 0.1).
        proprioception: Whether keys also hold the imitator's own state (§7.3).
        synchronize: Reset to the initial state at the start of every exposure (§7.2).
        proposals: Actions proposed by the generating mechanism per tick (``g``, §6.3).
        generator: Name of the generating mechanism (``random``, ``exhaustive`` or one
            registered with :func:`culture_sim.alice.register_generator`).
        correspondence: Which model joints each imitator joint is compared with
            (:class:`~culture_sim.rabit.correspondence.Correspondence`; default ``clamp``).
        history: ``h``: candidates are also scored on the last ``h`` executed actions plus
            the candidate against the model's last ``h + 1`` percepts (0 = off); with a
            granularity, on the last ``h`` executed sequences plus the candidate against the
            model's last ``h + 1`` segments.
        granularity: Model actions per key and imitator actions per answer
            (:class:`Granularity`; default 1 and 1).
    """

    metric: MetricWeights = field(default_factory=lambda: MetricWeights(1.0, 0.0, 0.0))
    looseness: float = 0.1
    proprioception: bool = False
    synchronize: bool = True
    proposals: int = 1
    generator: str = "random"
    correspondence: Correspondence = field(default_factory=Correspondence)
    history: int = 0
    granularity: Granularity = field(default_factory=Granularity)

    def __post_init__(self):
        object.__setattr__(self, "correspondence", Correspondence.of(self.correspondence))
        object.__setattr__(self, "granularity", Granularity.of(self.granularity))
        if isinstance(self.history, bool) or int(self.history) != self.history or self.history < 0:
            raise ValueError(f"an integer >= 0 for history, got {self.history!r}")
        if not isinstance(self.metric, MetricWeights):
            object.__setattr__(self, "metric", MetricWeights.of(self.metric))
        if not 0 <= self.looseness <= 1:
            raise ValueError(f"looseness must be in [0, 1], got {self.looseness}")
        if int(self.proposals) != self.proposals or self.proposals < 1:
            raise ValueError(f"proposals must be an integer >= 1, got {self.proposals}")
        if self.generator not in GENERATORS:
            raise ValueError(
                f"unknown generator {self.generator!r}; expected one of {sorted(GENERATORS)}"
            )

    @classmethod
    def of(cls, values: Mapping | AliceSettings | None = None, **overrides) -> AliceSettings:
        """Build from a mapping (e.g. a scenario's ``alice:`` block) plus overrides."""
        if isinstance(values, AliceSettings):
            base = {f: getattr(values, f) for f in values.__dataclass_fields__}
        else:
            base = dict(values or {})
        base.update(overrides)
        if "metric" in base and not isinstance(base["metric"], MetricWeights):
            base["metric"] = MetricWeights.of(base["metric"])
        return cls(**base)
