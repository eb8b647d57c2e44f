# Paper §6.1, Figure 4: the four model behaviours (a)-(d) of a 3-joint arm L = [20, 20, 20].
# Traces only: four demonstrators perform their 72-action pattern once; nobody imitates.
# The per-tick table (output.ticks) holds the tip positions the figure draws.
name: paper-fig4-behaviours
seed: 4
replicates: 1
exposures: 1
agents:
  - {id: a, lengths: [20, 20, 20], behaviour: paper.a}   # ([10,0,0] [0,10,0])^36
  - {id: b, lengths: [20, 20, 20], behaviour: paper.b}   # ([10,10,0]^9 [0,10,0]^9)^4
  - {id: c, lengths: [20, 20, 20], behaviour: paper.c}   # ([0,10,0]^9 [10,-10,10]^9)^4
  - {id: d, lengths: [20, 20, 20], behaviour: paper.d}   # ([10,0,0]^9 [0,0,10]^9)^4
graph: {kind: edges, edges: [[a, b]]}   # placeholder edge between demonstrators: no one learns
output: {ticks: true}
