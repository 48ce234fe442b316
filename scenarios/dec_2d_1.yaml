# Spec 06 §6.6.1, S2D-1 (thesis Table 6.1, Figs. 6.8a-6.9): one tracker localises a target from
# ranges every 2 s with the EKF in information form (Algorithm 6.1) and encircles it on its S-T
# curve; no coordination (v_c = 0).
name: dec_2d_1
description: one 2-D tracker, EKF in information form, Type II tracking (S2D-1)
model: dec
horizon: 450.0
seed: 10
graph:
  adjacency: [[0]]
solver: {method: LSODA, rtol: 1.0e-6, atol: 1.0e-8, max_step: 0.05}
output:
  dt: 0.1
dec:
  target: {kind: expression, components: ["20*sin(0.01*t + pi)", "0.3*t"]}
  range_std: 0.5
  curve: {omega_bar: 0.05, radii: [30.0, 30.0]}
  controller:
    type: II
    epsilon: [-0.5, 0.0]
    K_p: [0.4, 0.2]
    k_gamma: 500.0
  coordination: {mode: none}
  dekf:
    period: 2.0
    V: 0.1
    Q: [1.0e-3, 1.0e-3, 1.0e-4, 1.0e-4]
    substeps: 20
  trackers:
    # tracker 1 of S2D-3; gamma(0) = -pi/4, the same angle as 7 pi/4 (spec 06 §9.2)
    - {p: [0.0, -50.0], attitude: [0.0], gamma: -0.785398163, x_hat: [-20.0, -15.0, -0.5, 0.5], P0: [250.0, 150.0, 0.5, 0.5]}
  report: {tail: 100.0, after: 160.0, rate_after: 100.0, settle_xtilde: 3.0, settle_coord: 0.2}
