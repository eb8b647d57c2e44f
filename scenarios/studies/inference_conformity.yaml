# Inference study: recover conformity and copy noise from observed statistics (docs/inference.md).
# 20 identical [20,20,20] arms on a Watts-Strogatz small world (k=4, p=0.1, mutual observation);
# node 0 demonstrates pattern (a) and node 10 pattern (c); every imitator chooses whom to
# copy by conformist choice (exponent D = transmission.conformity) and copies with noise.
# The observations are made by the tool at known settings, then fitted:
#
#   culture-sim run scenarios/studies/inference_conformity.yaml --out reports/inference-observed \
#       --set transmission.conformity=3 --set transmission.noise=0.01
#   culture-sim infer scenarios/studies/inference_conformity.yaml --out reports/inference
name: study-inference-conformity
seed: 2701
replicates: 10
exposures: 10
population:
  size: 20
  embodiments:
    - {lengths: [20, 20, 20]}
  demonstrators:
    - {node: 0, behaviour: paper.a}
    - {node: 10, behaviour: paper.c}
graph: {kind: generator, name: watts_strogatz_graph, params: {k: 4, p: 0.1}}
alice: {metric: {action: 1}, looseness: 0.1}
transmission: {choice: conformist, conformity: 1.0, noise: 0.0}
inference:
  observed: ../../reports/inference-observed    # relative to this file
  parameters:
    transmission.conformity: {prior: uniform, low: 0.5, high: 5}
    transmission.noise: {prior: loguniform, low: 0.001, high: 0.2}
  statistics: [majority_share, traditions, spread_share, consensus]
  distance: standardised
  populations: 4
  particles: 50
  replicates: 1
