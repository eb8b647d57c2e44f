# Paper §8.1, Figure 10: a transmission chain, 3-DOF -> 2-DOF -> 3-DOF on pattern (b): transmission with variation.
# model0 -> imitator0 -> imitator1 (each observes only the previous arm); both imitators use
# the action metric. Generational protocol: imitator0 learns from model0 for 30 exposures, then
# performs one demonstration exposure (library actions only) which imitator1 learns from for
# 30 exposures. The paper does not say how long each learned; 30 exposures is well past the
# point where both have settled in pre-runs. Synchronised, looseness 0.1 (the §7 settings).
# 10 replicates (the paper shows one run).
name: paper-8.1-chain-fig10
seed: 81
replicates: 10
exposures: 30
protocol: generational
agents:
  - {id: model0, lengths: [20, 20, 20], behaviour: paper.b}
  - {id: imitator0, lengths: [30, 30]}
  - {id: imitator1, lengths: [20, 20, 20]}
graph: {kind: chain}
alice:
  metric: {action: 1, state: 0, effect: 0}
  looseness: 0.1
  proprioception: false
  synchronize: true
output: {ticks: true}
