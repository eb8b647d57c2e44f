# A ring of six arms with no demonstrator (Alissandrakis et al. 2004, section 8.2).
# Each arm imitates its counter-clockwise neighbour (the one before it; the first
# imitates the last). Libraries start empty, so the first actions are random; the ring
# settles on a shared behaviour, usually a different one in each run.
#
#   culture-sim run scenarios/ring.yaml
#   culture-sim run scenarios/ring.yaml --set "agents[0].lengths=[20,20,20]"   # one odd arm

name: ring-6
seed: 11
replicates: 4
exposures: 20                # windows of ticks_per_exposure ticks (no demonstrator here)
protocol: concurrent         # everyone steps together; needed for a graph with a cycle
ticks_per_exposure: 72       # length of an exposure window used to aggregate the records
max_period: 1                # "stable" = every arm repeating one action

agents:
  - {id: arm0, lengths: [15, 15, 15, 15]}
  - {id: arm1, lengths: [15, 15, 15, 15]}
  - {id: arm2, lengths: [15, 15, 15, 15]}
  - {id: arm3, lengths: [15, 15, 15, 15]}
  - {id: arm4, lengths: [15, 15, 15, 15]}
  - {id: arm5, lengths: [15, 15, 15, 15]}

graph: {kind: ring}          # arm5 -> arm0 -> arm1 -> ... (u -> v: v observes u)

alice:
  metric: {action: 1}        # the action metric (state and effect weights default to 0)
  looseness: 0.1
  synchronize: false         # no resets: each arm carries on from where it is
