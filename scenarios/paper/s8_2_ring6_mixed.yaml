# Paper §8.2, Figure 14: a ring of six arms alternating L = [20,20,20] (imitators 0, 2, 4) and
# L = [10,10,10,10,10] (imitators 1, 3, 5).
# Emergence of proto-culture: no demonstrator; each arm imitates the one counter-clockwise from
# it (graph kind ring: imitator i observes imitator i-1, imitator0 observes the last), action
# metric, no synchronisation, libraries empty at the start. An exposure is a 72-tick window
# (aggregation only). The paper gives neither the looseness nor the run length: looseness 0.1
# (the setting of §7), 60 windows (4320 ticks). 10 seeds, because the claim is about what
# different runs do (converge; to different behaviours).
name: paper-8.2-ring6-mixed
seed: 87
replicates: 10
exposures: 60
ticks_per_exposure: 72
agents:
  - {id: imitator0, lengths: [20, 20, 20]}
  - {id: imitator1, lengths: [10, 10, 10, 10, 10]}
  - {id: imitator2, lengths: [20, 20, 20]}
  - {id: imitator3, lengths: [10, 10, 10, 10, 10]}
  - {id: imitator4, lengths: [20, 20, 20]}
  - {id: imitator5, lengths: [10, 10, 10, 10, 10]}
graph: {kind: ring}
alice:
  metric: {action: 1, state: 0, effect: 0}
  looseness: 0.1
  proprioception: false
  synchronize: false
output: {ticks: true}
