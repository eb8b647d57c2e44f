# Paper §7.3, Figure 7: proprioceptive keys vs none.
# 10 runs x 10 exposures; in each run two imitators watch the same model, one whose library
# keys also hold its own state at observation time, the other not. Both synchronise and use the
# 10 % similarity threshold. All arms L = [20,20,20], model pattern (c), metric
# 1/2 action + 1/2 state. The ratio is proprioceptive / none (the paper's bottom panel).
name: paper-7.3-proprioception
seed: 73
replicates: 10
exposures: 10
agents:
  - {id: model0, lengths: [20, 20, 20], behaviour: paper.c}
  - {id: proprio, lengths: [20, 20, 20], alice: {proprioception: true}}
  - {id: noproprio, lengths: [20, 20, 20], alice: {proprioception: false}}
graph: {kind: edges, edges: [[model0, proprio], [model0, noproprio]]}
alice:
  metric: {action: 1, state: 1, effect: 0}
  looseness: 0.1
  proprioception: false
  synchronize: true
  proposals: 1
  generator: random
