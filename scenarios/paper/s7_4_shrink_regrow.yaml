# Paper §7.4, Figure 9: adapting to shrinking and regrowing after learning.
# The model (L = [20,20,20]) performs pattern (c). The imitator learns for 20 exposures at
# [20,20,20]; from exposure 20 each segment shrinks by one unit per exposure down to
# [10,10,10] (exposure 29), then grows back by one unit per exposure to [20,20,20]
# (exposure 39); 4 more exposures at full size show whether it recovered.
# Action metric, synchronised, looseness 0.1. 10 replicates (the paper shows one run).
name: paper-7.4-shrink-regrow
seed: 75
replicates: 10
exposures: 44
agents:
  - {id: model0, lengths: [20, 20, 20], behaviour: paper.c}
  - id: imitator0
    lengths: [20, 20, 20]
    embodiment_schedule:
      start: 20
      every: 1
      add: -1
      until: [10, 10, 10]
      then: {every: 1, add: 1, until: [20, 20, 20]}
graph: {kind: chain}
alice:
  metric: {action: 1, state: 0, effect: 0}
  looseness: 0.1
  proprioception: false
  synchronize: true
output: {ticks: true}
