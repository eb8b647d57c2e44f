# Paper §8.2, Figures 15-16: a ring of three arms, all L = [15,15,15,15] (two runs in the paper).
# Emergence of proto-culture: no demonstrator; each arm imitates the one counter-clockwise from
# it (graph kind ring: imitator i observes imitator i-1, imitator0 observes the last), action
# metric, no synchronisation, libraries empty at the start. An exposure is a 72-tick window
# (aggregation only). The paper gives neither the looseness nor the run length: looseness 0.1
# (the setting of §7), 60 windows (4320 ticks). 10 seeds, because the claim is about what
# different runs do (converge; to different behaviours).
name: paper-8.2-ring3
seed: 88
replicates: 10
exposures: 60
ticks_per_exposure: 72
agents:
  - {id: imitator0, lengths: [15, 15, 15, 15]}
  - {id: imitator1, lengths: [15, 15, 15, 15]}
  - {id: imitator2, lengths: [15, 15, 15, 15]}
graph: {kind: ring}
alice:
  metric: {action: 1, state: 0, effect: 0}
  looseness: 0.1
  proprioception: false
  synchronize: false
output: {ticks: true}
