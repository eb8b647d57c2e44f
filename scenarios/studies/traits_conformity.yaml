name: traits_conformity
description: >
  The textbook model of conformist transmission on ideal learners: 50 arms on a complete
  graph, 60 % starting with pattern (a) and 40 % with pattern (c), each copying exactly the
  behaviour of the model it attends to; conformity D = 1 (unbiased), 2 and 3.
seed: 26
replicates: 100
exposures: 5
learner: ideal
population:
  size: 50
  embodiments: [{lengths: [20, 20, 20]}]
  initial: {paper.a: 0.6, paper.c: 0.4}
graph: {kind: complete}
transmission: {choice: conformist}
sweep:
  transmission.conformity: [1.0, 2.0, 3.0]
measures: {}
output: {figures: false}
