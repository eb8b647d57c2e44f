# Study: action-sequence granularity (App. B, §7.5; alice.granularity, docs/alice.md).
# Two independent pairs learn side by side, concurrent protocol, 20 exposures:
#   s7: pattern (c) on [20,20,20] -> a [20,20,20] imitator (the §7 setting: 1/2 action +
#       1/2 state metric, looseness 0.1, synchronised, no proprioception);
#   c32: pattern (b) on [20,20,20] -> a 2-DOF [30,30] imitator (the first link of Fig. 10),
#       same settings.
# Swept: granularity 1, 2, 4, 8 and 72 (one key per exposure), each with the path match and
# the end-point match (k = 1 is the same under both). 10 proposals per decision so that the
# sequence search (3^(n k) candidates, App. B) gets some help; 5 replicates.
# Read: exposures.csv per agent and point: library_keys, error (learning speed and final
# error), trace and shape measures to the model (the character of the imitation).
# Runs on the compiled engine (equal bit for bit to the reference engine, docs/alice.md).
#
#   culture-sim run scenarios/studies/granularity.yaml --workers 2
name: study-granularity
seed: 915
replicates: 5
exposures: 20
agents:
  - {id: s7_model, lengths: [20, 20, 20], behaviour: paper.c}
  - {id: s7, lengths: [20, 20, 20]}
  - {id: c32_model, lengths: [20, 20, 20], behaviour: paper.b}
  - {id: c32, lengths: [30, 30]}
graph:
  kind: edges
  edges: [[s7_model, s7], [c32_model, c32]]
alice:
  metric: {action: 1, state: 1}
  looseness: 0.1
  proprioception: false
  synchronize: true
  proposals: 10
sweep:
  alice.granularity:
    - 1
    - 2
    - 4
    - 8
    - 72
    - {model: 2, match: end}
    - {model: 4, match: end}
    - {model: 8, match: end}
    - {model: 72, match: end}
output: {ticks: false}
