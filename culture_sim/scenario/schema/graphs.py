"""The ``graph`` block: who observes whom.

Chain, ring, star, complete, listed edges, a networkx generator or a file.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import (
    Discriminator,
    Field,
    Tag,
)

from .common import Strict


# --- graphs -----------------------------------------------------------------------------------
class ChainGraph(Strict):
    """Each agent observes the previous one, in the order listed."""

    kind: Literal["chain"] = "chain"


class RingGraph(Strict):
    """Each agent observes the one before it; the first observes the last."""

    kind: Literal["ring"] = "ring"


class StarGraph(Strict):
    """Every other agent observes the centre (``mutual``: the centre observes them too)."""

    kind: Literal["star"] = "star"
    center: str | None = Field(None, description="agent id; default the first agent")
    mutual: bool = False


class CompleteGraph(Strict):
    """Every agent observes every other."""

    kind: Literal["complete"] = "complete"


Edge = Annotated[list[Any], Field(min_length=2, max_length=3)]


class EdgesGraph(Strict):
    """Explicit edges ``[u, v]`` or ``[u, v, weight]``: v observes u."""

    kind: Literal["edges"] = "edges"
    edges: Annotated[list[Edge], Field(min_length=1)]
    undirected: bool = Field(False, description="each edge also the other way")


class GeneratorGraph(Strict):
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


class FileGraph(Strict):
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
