# Spec 06 §6.6.1, S2D-3 (thesis Table 6.1, Figs. 6.8b-6.10): three trackers localise and
# encircle a target from ranges every 2 s, fusing through the distributed EKF (periodic, every
# epoch) and coordinating their path parameters with coord messages every 0.1 s (spec 06 A7).
name: dec_2d_3
description: three 2-D trackers, periodic DEKF, coordination every 0.1 s (S2D-3)
model: dec
horizon: 450.0                  # 226 epochs k = 0..225
seed: 10
graph:
  edges: [[1, 2], [2, 3], [3, 1]]   # directed 3-cycle 1 -> 2 -> 3 -> 1 (spec 06 §1.4)
  directed: true
solver: {method: LSODA, rtol: 1.0e-6, atol: 1.0e-8, max_step: 0.05}
output:
  dt: 0.1
dec:
  target: {kind: expression, components: ["20*sin(0.01*t + pi)", "0.3*t"]}
  range_std: 0.5                # standard deviation (spec 06 A2)
  fusion_delay: 0.0             # fuse after every delivery of t_k
  curve: {omega_bar: 0.05, radii: [30.0, 30.0]}   # phases 0, 2 pi/3, 4 pi/3
  controller:
    type: II
    epsilon: [-0.5, 0.0]
    K_p: [0.4, 0.2]
    k_gamma: 500.0
    saturate: true              # v1 in [0, 2] m/s, omega_3 in [-0.4, 0.4] rad/s
  coordination: {mode: periodic, k_c: 0.2, period: 0.1}
  dekf:
    period: 2.0
    V: 0.1                      # 1/R with R = 10 m^2 (spec 06 A1; Table 6.1 prints 10)
    Q: [1.0e-3, 1.0e-3, 1.0e-4, 1.0e-4]
    substeps: 20                # 0.1 s prediction steps (spec 06 §5.2)
    pi_self: 0.5
  trackers:
    - {p: [0.0, -50.0], attitude: [0.0], gamma: 5.497787144, x_hat: [-20.0, -15.0, -0.5, 0.5], P0: [250.0, 150.0, 0.5, 0.5]}
    - {p: [30.0, 20.0], attitude: [1.570796327], gamma: 4.712388980, x_hat: [30.0, -35.0, -0.5, 0.5], P0: [250.0, 200.0, 0.5, 0.5]}
    - {p: [0.0, 30.0], attitude: [-1.570796327], gamma: 4.319689899, x_hat: [30.0, 0.0, -0.5, 0.5], P0: [150.0, 150.0, 0.5, 0.5]}
  report: {tail: 100.0, after: 225.0, rate_after: 100.0, settle_xtilde: 3.0, settle_coord: 0.2}
