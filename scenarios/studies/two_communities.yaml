# Study: two traditions on a graph of two communities, at two densities of bridges.
# 80 identical [20,20,20] arms in two communities of 40 (stochastic block model, edge
# probability 0.2 within a community, graphs made by graphs/make_graphs.py). Node 0 (first
# community) performs pattern (a), node 40 (second) pattern (c); everyone else learns (action
# metric, loose matching 0.1), observing its neighbours (mutual observation). Swept: the
# bridge density, 11 bridges (p = 0.005) or 82 (p = 0.05). 10 replicates of 20 exposures.
# Read: diffusion.csv per tradition and community (first 40 nodes / last 40 in
# exposures.csv), runs.csv, the figure diffusion_curves.png. Findings: docs/diffusion.md.
#
#   culture-sim run scenarios/studies/two_communities.yaml --workers 2
name: study-two-communities
seed: 80
replicates: 10
exposures: 20
population:
  size: 80
  embodiments:
    - {lengths: [20, 20, 20]}
  demonstrators:
    - {node: 0, behaviour: paper.a}
    - {node: 40, behaviour: paper.c}
graph: {kind: file, path: graphs/two_communities_sparse.graphml}
alice:
  metric: {action: 1}
  looseness: 0.1
sweep:
  graph.path: [graphs/two_communities_sparse.graphml, graphs/two_communities_dense.graphml]
