# Study: open diffusion of one behaviour on Zachary's karate club.
# The 34 members are 34 identical [20,20,20] arms; the club officer (node 33) performs
# pattern (c) and everyone else learns by ALICE (action metric, loose matching 0.1). Friends
# observe each other (undirected GraphML: mutual observation); an imitator attends to one
# friend per exposure, with probability in proportion to the edge weight (how many contexts
# the two met in). 20 replicates of 20 exposures.
# Read: runs.csv (spread_share, t50, spread_radius, acquisition_distance_rho),
# diffusion.csv, fidelity_by_distance.csv, transmission.csv and the figures
# diffusion_graph.png, diffusion_curves.png, fidelity_distance.png. Findings: docs/diffusion.md.
#
#   culture-sim run scenarios/studies/karate_one_tradition.yaml --workers 2
name: study-karate-one
seed: 34
replicates: 20
exposures: 20
population:
  size: 34
  embodiments:
    - {lengths: [20, 20, 20]}
  demonstrators:
    - {node: 33, behaviour: paper.c}
graph: {kind: file, path: graphs/karate.graphml}
alice:
  metric: {action: 1}
  looseness: 0.1
