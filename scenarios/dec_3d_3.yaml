# Spec 06 §6.6.2, S3D-3 (thesis Table 6.2, Figs. 6.11-6.13): three under-actuated 3-D trackers
# localise and encircle a diving target, with the periodic DEKF and coord messages every 0.1 s.
name: dec_3d_3
description: three 3-D trackers, periodic DEKF, coordination every 0.1 s (S3D-3)
model: dec
horizon: 200.0                  # 101 epochs k = 0..100
seed: 10
graph:
  edges: [[1, 2], [2, 3], [3, 1]]
  directed: true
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
    saturate: true              # v1 in [0, 10] m/s, body rates in [-1, 1] rad/s
  coordination: {mode: periodic, k_c: 0.2, period: 0.1}
  dekf:
    period: 2.0
    V: 1.0                      # Table 6.2 "V = sigma = 1" (spec 06 A1)
    Q: [1.0e-3, 1.0e-3, 1.0e-3, 1.0e-4, 1.0e-4, 1.0e-4]
    substeps: 20
    pi_self: 0.5
  trackers:
    # attitude = Euler angles (phi, theta, psi), ZYX
    - {p: [55.0, -60.0, 25.0], attitude: [0.0, 0.0, 3.141592654], gamma: 5.497787144, x_hat: [-30.0, 12.0, -25.0, 0.2, 0.2, -0.1], P0: [100.0, 100.0, 100.0, 1.0, 1.0, 0.1]}
    - {p: [80.0, 35.0, -50.0], attitude: [-0.785398163, 0.0, 1.570796327], gamma: 4.712388980, x_hat: [20.0, -12.0, -21.0, 0.2, 0.2, -0.1], P0: [100.0, 100.0, 100.0, 1.0, 1.0, 0.1]}
    - {p: [-70.0, 75.0, -4.0], attitude: [0.0, 0.0, 0.0], gamma: 4.0, x_hat: [20.0, 20.0, -21.0, 0.2, 0.2, -0.1], P0: [200.0, 100.0, 100.0, 1.0, 1.0, 0.1]}
  report: {tail: 100.0, after: 100.0, rate_after: 100.0, settle_xtilde: 8.0, settle_coord: 0.2}
