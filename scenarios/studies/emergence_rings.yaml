# Study: emergence of proto-culture on rings of growing size (paper §8.2, Figs. 13-16, which
# show rings of 3 and 6). Identical arms [15,15,15,15], no demonstrator, each arm observes the
# one before it (the first observes the last), action metric, no synchronisation, empty
# libraries. Ring sizes 3, 6, 12 and 24, 20 replicates each, 40 windows of 72 ticks.
# max_period 24: a pattern travelling round a ring of n repeats every n ticks (see
# topology.yaml), so the detector accepts periods up to the largest ring.
# Read: runs.csv per size (converged_tick, traditions, consensus) and the figures
# study_convergence.png and study_diversity.png.
#
#   culture-sim run scenarios/studies/emergence_rings.yaml --workers 2
name: study-emergence-rings
seed: 1316
replicates: 20
exposures: 40
ticks_per_exposure: 72
max_period: 24
population:
  size: 6
  embodiments:
    - {lengths: [15, 15, 15, 15], share: 1}
graph: {kind: ring}
alice:
  metric: {action: 1, state: 0, effect: 0}
  looseness: 0.1
  proprioception: false
  synchronize: false
sweep:
  population.size: [3, 6, 12, 24]
output: {ticks: false}
