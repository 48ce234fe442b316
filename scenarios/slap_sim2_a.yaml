# Spec 05 §6.3, Sim 2-A (thesis Fig. 5.12): two trackers, two targets at 5 m and 8 m depth,
# velocity known; rho = (0.01, 0, 1) with E = diag(0.001, 0.01). Target 2's prior and the
# trackers' initial states are spec 05 A9's.
extends: slap_base.yaml
name: slap_sim2_a
description: Sim 2-A, two trackers pursue two targets, known velocity (Fig. 5.12)
graph:
  edges: [[1, 3], [2, 3]]       # trackers 1, 2 <-> fusion centre 3
  directed: false
slap:
  mpc: {rho: [0.01, 0.0, 1.0], E: [0.001, 0.01]}
  trackers:
    - {state: [-50.0, 0.0, 0.0, 1.0, 0.0], depth: 0.0}
    - {state: [40.0, -30.0, 1.570796327, 1.0, 0.0], depth: 0.0}
  targets:
    - {start: [5.0, -5.0], depth: 5.0, prior: [-25.0, -20.0], prior_cov: [200.0, 200.0]}
    - {start: [0.0, 0.0], depth: 8.0, prior: [-8.0, 6.0], prior_cov: [200.0, 200.0]}
