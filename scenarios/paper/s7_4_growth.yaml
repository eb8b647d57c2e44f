# Paper §7.4, Figure 8: learning while the body grows.
# The model (L = [20,20,20]) performs pattern (d); the imitator starts at [10,10,10] and every
# two exposures each segment grows by one unit. With this rule the arm is [19,19,19] in
# exposures 18-19 and [20,20,20] from exposure 20 (0-based), so 21 exposures show the paper's
# "after twenty exposures ... the same size" as one full exposure at the model's size.
# Action metric, synchronised (the paper: "the synchronization with the model guarantees ..."),
# looseness 0.1 (the paper's setting from §7). 10 replicates (the paper shows one run).
name: paper-7.4-growth
seed: 74
replicates: 10
exposures: 21
agents:
  - {id: model0, lengths: [20, 20, 20], behaviour: paper.d}
  - id: imitator0
    lengths: [10, 10, 10]
    embodiment_schedule: {every: 2, add: 1, until: [20, 20, 20]}
graph: {kind: chain}
alice:
  metric: {action: 1, state: 0, effect: 0}
  looseness: 0.1
  proprioception: false
  synchronize: true
output: {ticks: true}
