# Study: replication fidelity along a 20-generation transmission chain of heterogeneous arms
# (paper §8.1 and Figs. 10-12, extended from 3 arms to 21), under the action, state and effect
# metrics (one sweep point each).
# g00 demonstrates pattern (b) on [20,20,20]; generation k observes only generation k-1. The
# embodiments cycle [20,20,20] -> [30,30] -> [10]*6 -> [15]*4 (all reach 60, so distances in
# length units compare), so every link changes the joint count. Generational protocol: each
# generation learns for 10 exposures from its parent's demonstration exposure (exploration
# off), then demonstrates to the next. Synchronised, looseness 0.1 (the §7 settings),
# 10 proposals per tick (so that the 6-joint arms find their correspondences within the 10
# exposures; see docs/measures.md). 10 replicates per metric.
# Read: exposures.csv, the demonstration exposure (exposure = 10) of each generation, against
# the origin (g00) and the parent; figure study_fidelity.png.
#
#   culture-sim run scenarios/studies/fidelity_chain.yaml --workers 2
name: study-fidelity-chain
seed: 8120
replicates: 10
exposures: 10
protocol: generational
agents:
  - {id: g00, lengths: [20, 20, 20], behaviour: paper.b}
  - {id: g01, lengths: [30, 30]}
  - {id: g02, lengths: [10, 10, 10, 10, 10, 10]}
  - {id: g03, lengths: [15, 15, 15, 15]}
  - {id: g04, lengths: [20, 20, 20]}
  - {id: g05, lengths: [30, 30]}
  - {id: g06, lengths: [10, 10, 10, 10, 10, 10]}
  - {id: g07, lengths: [15, 15, 15, 15]}
  - {id: g08, lengths: [20, 20, 20]}
  - {id: g09, lengths: [30, 30]}
  - {id: g10, lengths: [10, 10, 10, 10, 10, 10]}
  - {id: g11, lengths: [15, 15, 15, 15]}
  - {id: g12, lengths: [20, 20, 20]}
  - {id: g13, lengths: [30, 30]}
  - {id: g14, lengths: [10, 10, 10, 10, 10, 10]}
  - {id: g15, lengths: [15, 15, 15, 15]}
  - {id: g16, lengths: [20, 20, 20]}
  - {id: g17, lengths: [30, 30]}
  - {id: g18, lengths: [10, 10, 10, 10, 10, 10]}
  - {id: g19, lengths: [15, 15, 15, 15]}
  - {id: g20, lengths: [20, 20, 20]}
graph: {kind: chain}
alice:
  metric: {action: 1, state: 0, effect: 0}
  looseness: 0.1
  proprioception: false
  synchronize: true
  proposals: 10
sweep:
  alice.metric:
    - {action: 1, state: 0, effect: 0}
    - {action: 0, state: 1, effect: 0}
    - {action: 0, state: 0, effect: 1}
output: {ticks: false}
