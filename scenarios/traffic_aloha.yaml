# Spec 07 §9.2 (NET-ALOHA-1): 50 Poisson senders and one sink on a star, pure ALOHA, no
# propagation delay, 1 s packets; the sweep runs the offered load G = 50 rate x 1 s over
# 0.25, 0.5, 1 and 2 against the exact finite-N throughput S_N (Abramson's G exp(-2G) as N grows).
name: traffic_aloha
description: 50 Poisson senders to one sink over pure ALOHA, 1 s packets (NET-ALOHA-1)
model: traffic
horizon: 20000.0
seed: 1
graph:
  edges: [[1, 51], [2, 51], [3, 51], [4, 51], [5, 51], [6, 51], [7, 51], [8, 51], [9, 51], [10, 51],
          [11, 51], [12, 51], [13, 51], [14, 51], [15, 51], [16, 51], [17, 51], [18, 51], [19, 51],
          [20, 51], [21, 51], [22, 51], [23, 51], [24, 51], [25, 51], [26, 51], [27, 51], [28, 51],
          [29, 51], [30, 51], [31, 51], [32, 51], [33, 51], [34, 51], [35, 51], [36, 51], [37, 51],
          [38, 51], [39, 51], [40, 51], [41, 51], [42, 51], [43, 51], [44, 51], [45, 51], [46, 51],
          [47, 51], [48, 51], [49, 51], [50, 51]]
  directed: true
channel:
  delay: {model: constant, value: 0.0}
  mac: {model: aloha}
  phy: {bit_rate: 64.0}         # a 64-bit data message (no payload numbers): 1 s on the air
solver: {lookahead: 20000.0, lti_scan_step: 1000.0}   # nothing to scan: an agent waits for its arrivals
output:
  dt: 20000.0                   # the results are the event rows
traffic:
  rate: 0.01                    # G = 50 x 0.01 x 1 s = 0.5
  sink: 51
sweep:
  grid:
    traffic.rate: [0.005, 0.01, 0.02, 0.04]
