# ALICE and the ideal copier side by side: 30 arms on a small world (Watts-Strogatz k=4,
# p=0.1, mutual observation), node 0 demonstrates pattern (c), every other arm chooses its
# model by conformist choice (D = 3). Swept: the learner (alice | ideal) and whether arms that
# have not performed yet form a class (naive: count | ignore). Read the share of imitators
# performing the demonstrator's tradition per exposure and t50_acquired / t50 in runs.csv.
# Findings: docs/transmission.md.
name: traits_side_by_side
seed: 2604
replicates: 10
exposures: 12
population:
  size: 30
  embodiments: [{lengths: [20, 20, 20]}]
  demonstrators: [{node: 0, behaviour: paper.c}]
graph: {kind: generator, name: watts_strogatz_graph, params: {k: 4, p: 0.1}}
alice:
  metric: {action: 1, state: 0, effect: 0}
  looseness: 0.1
transmission: {choice: conformist, conformity: 3.0}
sweep:
  learner: [alice, ideal]
  transmission.naive: [count, ignore]
output: {figures: false}
