# Spec 05 §6.1 (thesis Table 5.1): surface trackers localise and pursue underwater targets
# drifting in u(q) = [0.2 + 0.1 cos(0.1 x), 0.2 + 0.1 sin(0.1 x)] m/s from ranges every 2 s;
# a fusion centre runs one EKF per target and the MPC of Definition 5.1 (horizon 6 steps) and
# sends each tracker its plan. As it stands this is Sim 1-A: one tracker, one target, model A
# (the target's velocity known), rho = (0.01, 0, 0). slap_sim1_a etc. extend it.
name: slap_base
description: one tracker pursues one target, known velocity (Sim 1-A set-up, Table 5.1)
model: slap
horizon: 400.0                  # 200 MPC steps (spec 05 A9)
seed: 1
graph:
  edges: [[1, 2]]               # tracker 1 <-> fusion centre 2
  directed: false
output:
  dt: 1.0
slap:
  target_model: A
  period: 2.0
  sigma: 0.5
  r_star: 100.0
  d_max: 100.0                  # spec 05 A9
  centre: [0.0, 0.0]
  compute_time: 0.0
  limits: {v_min: 0.0, v_max: 4.0, r_min: -0.2, r_max: 0.2, a_v_min: -0.1, a_v_max: 0.1, a_r_min: -0.01, a_r_max: 0.01}
  mpc: {steps: 6, substeps: 4, rho: [0.01, 0.0, 0.0], E: [0.001, 0.01], K: [1.0, 1.0], multistart: true}
  ekf: {q_a: 1.0e-4, q_tilde: 1.0e-5}
  field: {a: 0.2, b: 0.1, k: 0.1}
  trackers:
    - {state: [-50.0, -50.0, 0.785398163, 1.0, 0.0], depth: 0.0}   # spec 05 §6.2 ASSUMPTION
  targets:
    - {start: [5.0, -5.0], depth: 5.0, prior: [-25.0, -20.0], prior_cov: [200.0, 200.0]}
  report: {tail_start: 200.0, t_check: 100.0, encircle_start: 100.0}
