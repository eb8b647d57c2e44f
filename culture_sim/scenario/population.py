"""The agents of a ``population:`` block: embodiments laid on the nodes, demonstrators placed.

:func:`population_entries` gives one :class:`~culture_sim.scenario.agents.Entry` per node
(agents ``"0"`` .. ``"size-1"``, or the nodes of a graph file by name). The embodiments are
laid on the nodes by largest-remainder counts of their shares (:func:`largest_remainder`),
shuffled with ``[seed, 1]`` for ``assign: random``; the ``initial`` behaviours are laid on
the learners the same way, shuffled with ``[seed, 3]``.

Examples:
    >>> largest_remainder(10, [1, 1, 1])
    [4, 3, 3]
"""

from __future__ import annotations

import numpy as np

from .agents import Entry, Setting
from .errors import ScenarioError
from .graphs import file_agent_ids

__all__ = ["population_entries", "largest_remainder"]


def population_entries(data: dict, seed: int) -> list[Entry]:
    """The entries of a ``population:`` block: one per node, its demonstrators in place."""
    pop = dict(data["population"])
    names = _file_names(data, pop)
    if names is not None:
        pop["size"] = len(names)
    layout = _layout(pop, seed)
    demos = _demonstrator_nodes(pop, names)
    initial = _initial_layout(pop, demos, seed)
    learner = Setting(
        pop["learner"] or data["learner"],
        "population.learner" if pop["learner"] else "learner",
    )
    alice = Setting(pop["alice"], "population.alice")
    transmission = Setting(pop["transmission"], "population.transmission")
    no_schedule, no_initial = Setting(None, ""), Setting(None, "population.initial")
    entries = []
    for node in range(pop["size"]):
        p = f"population (node {node})"
        lengths = pop["embodiments"][layout[node]]["lengths"]
        beh, bpath = None, p
        if node in demos:
            k, d = demos[node]
            lengths = d["lengths"] or lengths
            beh, bpath = d["behaviour"], f"population.demonstrators[{k}].behaviour"
            p = f"population.demonstrators[{k}]"
        entries.append(
            Entry(
                path=p,
                id=names[node] if names else str(node),
                lengths=lengths,
                behaviour=beh,
                behaviour_path=bpath,
                alice=alice,
                schedule=no_schedule,
                transmission=transmission,
                learner=learner,
                initial=Setting(initial[node], no_initial.path) if node in initial else no_initial,
            )
        )
    return entries


def _file_names(data: dict, pop: dict) -> list[str] | None:
    """The agent ids of a population on a graph file (checked against ``size``), else None."""
    if data["graph"]["kind"] != "file":
        return None
    names = file_agent_ids(data["graph"]["path"], data["graph"].get("format", "auto"))
    if pop["size"] is not None and pop["size"] != len(names):
        raise ScenarioError(
            "population.size",
            f"the graph file's node count {len(names)} (or no size)",
            str(pop["size"]),
        )
    return names


def _demonstrator_nodes(pop: dict, names: list[str] | None) -> dict[int, tuple[int, dict]]:
    """Node number -> (position in ``population.demonstrators``, the demonstrator)."""
    position = {n: k for k, n in enumerate(names or [])}
    demos: dict[int, tuple[int, dict]] = {}
    for k, d in enumerate(pop["demonstrators"]):
        if isinstance(d["node"], str):
            if d["node"] not in position:
                shown = ", ".join((names or [])[:8]) + (", ..." if len(names or []) > 8 else "")
                raise ScenarioError(
                    f"population.demonstrators[{k}].node",
                    "a node number, or a node name of the graph file"
                    + (f" ({shown})" if names else ""),
                    repr(d["node"]),
                )
            d = {**d, "node": position[d["node"]]}
        if d["node"] >= pop["size"]:
            raise ScenarioError(
                f"population.demonstrators[{k}].node",
                f"a node below the population size {pop['size']}",
                str(d["node"]),
            )
        if d["node"] in demos:
            raise ScenarioError(
                f"population.demonstrators[{k}].node",
                f"a node not already given (demonstrators[{demos[d['node']][0]}])",
                str(d["node"]),
            )
        demos[d["node"]] = (k, d)
    return demos


def largest_remainder(size: int, shares: list[float]) -> list[int]:
    """Largest-remainder counts of ``size`` items in proportion to ``shares``.

    Ties go to the share listed first.
    """
    total = sum(shares)
    exact = [size * s / total for s in shares]
    counts = [int(np.floor(x)) for x in exact]
    order = sorted(range(len(shares)), key=lambda j: (-(exact[j] - counts[j]), j))
    for j in order[: size - sum(counts)]:
        counts[j] += 1
    return counts


def _layout(pop: dict, seed: int) -> list[int]:
    """Embodiment index of each node of a population."""
    counts = largest_remainder(pop["size"], [e["share"] for e in pop["embodiments"]])
    if pop["assign"] == "alternate":
        slots = sorted(((k + 0.5) / c, j) for j, c in enumerate(counts) for k in range(c))
        return [j for _, j in slots]
    layout = [j for j, c in enumerate(counts) for _ in range(c)]
    if pop["assign"] == "random":
        layout = np.random.default_rng([seed, 1]).permutation(layout).tolist()
    return layout


def _initial_layout(pop: dict, demos: dict, seed: int) -> dict[int, str]:
    """Which learner node of a population starts with which ``population.initial`` behaviour.

    Largest-remainder counts of the learners (shares summing below 1 leave the rest
    outstretched), laid on the learner nodes in an order shuffled per run.
    """
    shares = pop.get("initial") or {}
    if not shares:
        return {}
    learners = [n for n in range(pop["size"]) if n not in demos]
    texts = list(shares)
    rest = max(0.0, 1.0 - sum(shares.values()))
    counts = largest_remainder(len(learners), [shares[t] for t in texts] + [rest])
    order = np.random.default_rng([seed, 3]).permutation(len(learners)).tolist()
    out, k = {}, 0
    for text, c in zip(texts, counts, strict=False):
        for node in order[k : k + c]:
            out[learners[node]] = text
        k += c
    return out
