# A sweep: exact vs loose perceptual matching (Alissandrakis et al. 2004, section 7.1).
# One 3-joint imitator learns pattern (c) with the 1/2 action + 1/2 state metric.
# Every combination of the swept values is run (a full grid), `replicates` times each;
# each value appears as its own column of exposures.csv and runs.csv, and the learning
# curves figure draws one curve per point with the ratio to the first point below.
#
#   culture-sim run scenarios/sweep.yaml --workers 2
#   culture-sim run scenarios/sweep.yaml --set "sweep.alice.synchronize=[true, false]"

name: sweep-looseness
seed: 2004
replicates: 10
exposures: 10

agents:
  - {id: model0, lengths: [20, 20, 20], behaviour: paper.c}
  - {id: imitator0, lengths: [20, 20, 20]}

alice:
  metric: {action: 1, state: 1}
  synchronize: true
  proprioception: false

sweep:                       # dotted path -> list of values (agents[1].lengths works too)
  alice.looseness: [0.0, 0.1]
