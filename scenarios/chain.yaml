# The paper's transmission chain (Alissandrakis et al. 2004, section 8.1):
# a 3-joint demonstrator performs pattern (b); a 2-joint arm [30, 30] learns it;
# a 3-joint arm learns from the 2-joint arm. With the action metric the behaviour
# varies along the chain (different actions, similar trace).
#
#   culture-sim validate scenarios/chain.yaml     # check it, show every default
#   culture-sim run scenarios/chain.yaml          # writes reports/chain-3-2-3/
#
# This is also the README's main job (the embedded default of `culture-sim run`,
# culture_sim/data/quickstart.yaml): 10 replicates, well under a minute on 2 cores.

name: chain-3-2-3            # names the results folder: [A-Za-z0-9_.-]+
seed: 7                      # master seed; each run's seed is derived from it
replicates: 10               # independent runs (different seeds)
exposures: 20                # learning exposures per generation
protocol: generational       # generation g learns from g-1's learned behaviour

agents:                      # in order; an agent with a behaviour is a demonstrator
  - id: model0
    lengths: [20, 20, 20]
    behaviour: paper.b       # = ([10,10,0]^9 [0,10,0]^9)^4, 72 actions (one exposure)
  - id: imitator0
    lengths: [30, 30]        # a 2-joint arm: a different embodiment
  - id: imitator1
    lengths: [20, 20, 20]

graph: {kind: chain}         # each agent observes the previous one

alice:                       # settings of every imitator (an agent may override keys)
  metric: {action: 1, state: 0, effect: 0}   # the action metric of section 8
  looseness: 0.1             # loose perceptual matching, the paper's 10 % margin
  proprioception: false
  synchronize: true          # reset to the outstretched pose at each exposure
  proposals: 1               # actions proposed per tick by the generating mechanism
  generator: random

output: {ticks: true}        # also write ticks.csv (traces of every exposure)
