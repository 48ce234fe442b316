# Spec 06 §6.6.2, S3D-1 (thesis Table 6.2, Figs. 6.11-6.12): tracker 1 of S3D-3 alone, with the
# EKF in information form (Algorithm 6.1); no coordination.
name: dec_3d_1
description: one 3-D tracker, EKF in information form, Type II tracking (S3D-1)
model: dec
horizon: 200.0
seed: 10
graph:
  adjacency: [[0]]
solver: {method: LSODA, rtol: 1.0e-6, atol: 1.0e-8, max_step: 0.05}
output:
  dt: 0.1
dec:
  target: {kind: expression, components: ["30*sin(0.01*t + pi)", "0.1*t", "-0.5*t"]}
  range_std: 0.5
  curve: {omega_bar: 0.1, radii: [80.0, 80.0, 50.0], c: 2.0}
  controller:
    type: II
    epsilon: [-1.0, -1.0, 0.0]
    K_p: [0.2, 0.2, 0.2]
    k_gamma: 200.0
  coordination: {mode: none}
  dekf:
    period: 2.0
    V: 1.0
    Q: [1.0e-3, 1.0e-3, 1.0e-3, 1.0e-4, 1.0e-4, 1.0e-4]
    substeps: 20
  trackers:
    - {p: [55.0, -60.0, 25.0], attitude: [0.0, 0.0, 3.141592654], gamma: 5.497787144, x_hat: [-30.0, 12.0, -25.0, 0.2, 0.2, -0.1], P0: [100.0, 100.0, 100.0, 1.0, 1.0, 0.1]}
  report: {tail: 100.0, after: 100.0, rate_after: 100.0, settle_xtilde: 8.0, settle_coord: 0.2}
