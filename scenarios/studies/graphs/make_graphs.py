"""Write the graph files of the diffusion studies (run from the repository root).

    python scenarios/studies/graphs/make_graphs.py

- ``karate.graphml``: Zachary's karate club (networkx ``karate_club_graph``: 34 members, 78
  friendships, edge ``weight`` = the number of contexts the two met in, node ``club``). Node
  0 is the instructor ("Mr. Hi"), node 33 the club officer: the two leaders of the split.
- ``two_communities_sparse.graphml`` / ``two_communities_dense.graphml``: stochastic block
  models of two communities of 40 (within-community edge probability 0.2), with bridge
  probability 0.005 (11 bridges in the file) and 0.05 (82 bridges), seed 12; each is the first seed
  from 12 on whose graph is connected.
"""

from pathlib import Path

import networkx as nx

HERE = Path(__file__).resolve().parent


def two_communities(p_out: float, seed: int = 12) -> nx.Graph:
    """Two communities of 40 nodes (inner density 0.2, between them ``p_out``), connected."""
    while True:
        g = nx.stochastic_block_model([40, 40], [[0.2, p_out], [p_out, 0.2]], seed=seed)
        if nx.is_connected(g):
            break
        seed += 1
    out = nx.Graph()
    out.add_nodes_from(g.nodes)  # plain nodes: the block is the node number's half
    out.add_edges_from(g.edges)
    return out


if __name__ == "__main__":
    nx.write_graphml(nx.karate_club_graph(), HERE / "karate.graphml")
    nx.write_graphml(two_communities(0.005), HERE / "two_communities_sparse.graphml")
    nx.write_graphml(two_communities(0.05), HERE / "two_communities_dense.graphml")
    for f in sorted(HERE.glob("*.graphml")):
        g = nx.read_graphml(f)
        print(f.name, g.number_of_nodes(), "nodes", g.number_of_edges(), "edges")
