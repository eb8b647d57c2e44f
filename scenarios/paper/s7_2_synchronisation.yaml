# Paper §7.2, Figure 6: synchronisation vs none.
# 10 runs x 10 exposures; in each run two imitators watch the same model, one reset to the
# initial (outstretched) state at the start of every exposure, the other never reset. Both use
# the 10 % similarity threshold and no proprioceptive matching. All arms L = [20,20,20], model
# pattern (c), metric 1/2 action + 1/2 state. Figure 6: top = sync, middle = none,
# bottom = sync / none.
name: paper-7.2-synchronisation
seed: 72
replicates: 10
exposures: 10
agents:
  - {id: model0, lengths: [20, 20, 20], behaviour: paper.c}
  - {id: sync, lengths: [20, 20, 20], alice: {synchronize: true}}
  - {id: nosync, lengths: [20, 20, 20], alice: {synchronize: false}}
graph: {kind: edges, edges: [[model0, sync], [model0, nosync]]}
alice:
  metric: {action: 1, state: 1, effect: 0}
  looseness: 0.1
  proprioception: false
  synchronize: true
  proposals: 1
  generator: random
