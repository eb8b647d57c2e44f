# A heterogeneous population on a Watts-Strogatz small world.
# 60 arms, half with 3 joints [20,20,20] and half with 5 joints [10,10,10,10,10], laid out
# at random on the nodes (a new layout and a new graph in each run). Node 0 demonstrates
# pattern (c) on a 3-joint arm; everyone else learns from its neighbours, all at once.
# Undirected edges of the generator mean mutual observation; an arm with several
# neighbours attends to one of them per exposure.
#
#   culture-sim run scenarios/small_world.yaml --workers 2
#   culture-sim run scenarios/small_world.yaml --set population.size=500 --set exposures=30

name: small-world-60
seed: 3
replicates: 3
exposures: 15
protocol: concurrent

population:
  size: 60                   # agents "0" .. "59" (their node numbers)
  embodiments:               # shares are normalised; counts by largest remainder
    - {lengths: [20, 20, 20], share: 0.5}
    - {lengths: [10, 10, 10, 10, 10], share: 0.5}
  assign: random             # random (per run) | blocks (in the order listed) | alternate
  demonstrators:
    - {node: 0, behaviour: paper.c, lengths: [20, 20, 20]}

graph:
  kind: generator
  name: watts_strogatz_graph # a networkx generator from the allow-list (docs/scenarios.md)
  params: {k: 4, p: 0.1}     # n is the population size; seed comes from the run's seed

alice:
  metric: {action: 1, state: 1}   # the paper's 1/2 action + 1/2 state metric
  looseness: 0.1
  synchronize: true
