"""The in-process workloads, built directly from AgentSpec / CultureModel (no scenario layer)."""

from __future__ import annotations

import networkx as nx
import numpy as np

from culture_sim.alice.settings import AliceSettings
from culture_sim.model.agents import AgentSpec
from culture_sim.rabit.behaviour import resolve_behaviour

#: Embodiments of W2's imitators, cycled over the agents (3, 4 and 5 joints).
W2_EMBODIMENTS = ((20.0, 20.0, 20.0), (15.0, 15.0, 15.0, 15.0), (12.0, 12.0, 12.0, 12.0, 12.0))

#: The §7.1 settings of W1 (sync on; 1/2 action + 1/2 state).
W1_SETTINGS = {
    "loose": dict(metric={"action": 1, "state": 1}, looseness=0.1),
    "exact": dict(metric={"action": 1, "state": 1}, looseness=0.0),
    "proprioceptive": dict(metric={"action": 1, "state": 1}, looseness=0.1, proprioception=True),
}


def w1_specs(setting: str) -> tuple[list[AgentSpec], nx.DiGraph]:
    """One demonstrator on pattern (c) and one [20,20,20] ALICE imitator (§7.1)."""
    alice = AliceSettings.of(W1_SETTINGS[setting], synchronize=True)
    specs = [
        AgentSpec("demo", (20.0, 20.0, 20.0), behaviour=resolve_behaviour("paper.c")),
        AgentSpec("imitator", (20.0, 20.0, 20.0), alice=alice),
    ]
    g = nx.DiGraph([("demo", "imitator")])
    return specs, g


def w2_specs(
    n_agents: int = 10_000, n_demonstrators: int = 5, seed: int = 0
) -> tuple[list[AgentSpec], nx.DiGraph]:
    """W2: Watts-Strogatz (k=4, p=0.1), mutual observation, demonstrators on pattern (c).

    Agents are nodes ``0 .. n-1`` of a Watts-Strogatz graph; every undirected edge becomes a
    pair of observation edges. ``n_demonstrators`` nodes, evenly spaced around the ring,
    perform pattern (c) on ``[20,20,20]``; all others are ALICE imitators with the action
    metric, looseness 0.1, default settings otherwise (synchronised), embodiments cycling
    over 3, 4 and 5 joints.
    """
    ws = nx.watts_strogatz_graph(n_agents, 4, 0.1, seed=seed)
    demos = set(np.linspace(0, n_agents, n_demonstrators, endpoint=False).astype(int).tolist())
    pattern = resolve_behaviour("paper.c")
    alice = AliceSettings.of({"metric": {"action": 1}, "looseness": 0.1})
    specs = []
    for v in range(n_agents):
        if v in demos:
            specs.append(AgentSpec(f"a{v}", (20.0, 20.0, 20.0), behaviour=pattern))
        else:
            specs.append(AgentSpec(f"a{v}", W2_EMBODIMENTS[v % 3], alice=alice))
    g = nx.DiGraph()
    g.add_nodes_from(s.id for s in specs)
    for u, v in ws.edges():
        g.add_edge(f"a{u}", f"a{v}")
        g.add_edge(f"a{v}", f"a{u}")
    return specs, g
