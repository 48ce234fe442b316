# Spec 06 §8 S3 / §10.1 D3: the coordination layer alone under ideal tracking (e = 0), Type I,
# with continuous (oracle) communication on the directed 3-cycle: ||xi(t)|| = e^{-1.5 k_c t}
# ||xi(0)|| exactly. `dec.coordination.mode: etc` gives D4 (the trigger (6.75)), `periodic`
# coord messages every 0.1 s through the channel.
name: dec_coordination_2d
description: path-parameter coordination of three ideal trackers (D3, D4)
model: dec_coordination
horizon: 250.0
seed: 10
graph:
  edges: [[1, 2], [2, 3], [3, 1]]
  directed: true
output:
  dt: 0.1
dec:
  curve: {omega_bar: 0.05}
  coordination:
    mode: continuous            # continuous (oracle) | periodic | etc
    k_c: 0.2
    period: 0.1
    threshold: {kind: exp_decay, c0: 0.1, c1: 2.0, c2: 0.05}   # h(t) of (6.81)
  trackers:
    - {gamma: 5.497787144}
    - {gamma: 4.712388980}
    - {gamma: 4.319689899}
  report: {tail: 50.0, after: 200.0, rate_after: 100.0, settle_coord: 0.2}
