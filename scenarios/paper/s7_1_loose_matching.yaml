# Paper §7.1, Figure 5: loose vs exact perceptual matching.
# 10 runs x 10 exposures; in each run two imitators watch the same model (as in the paper:
# "two imitating agents trying to imitate a model agent"), one requiring an exact key match
# (looseness 0), the other accepting the 10 % margin (looseness 0.1). Both synchronise with the
# model and use no proprioceptive matching. All arms L = [20,20,20], model pattern (c), metric
# 1/2 action + 1/2 state. Figure 5: top = loose, middle = exact, bottom = loose / exact.
name: paper-7.1-loose-matching
seed: 71
replicates: 10
exposures: 10
agents:
  - {id: model0, lengths: [20, 20, 20], behaviour: paper.c}
  - {id: loose, lengths: [20, 20, 20], alice: {looseness: 0.1}}
  - {id: exact, lengths: [20, 20, 20], alice: {looseness: 0.0}}
graph: {kind: edges, edges: [[model0, loose], [model0, exact]]}
alice:
  metric: {action: 1, state: 1, effect: 0}
  looseness: 0.1
  proprioception: false
  synchronize: true
  proposals: 1
  generator: random
