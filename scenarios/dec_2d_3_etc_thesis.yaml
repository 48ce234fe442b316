# E2D-3 with the thesis taken literally (spec 06 §10 A1, A3, A4): V = 10 as Table 6.1 prints it,
# one prediction step per epoch (M = 1, Q once per 2 s) and the literal rule (6.68)/(6.80),
# D >= 15 e^(-0.05 k) + 3 with k = t / 2 s the epoch index, i.e. g(t) = 3 + 15 e^(-0.025 t).
name: dec_2d_3_etc_thesis
description: E2D-3 with the literal thesis parameters (V = 10, M = 1, g of (6.80))
model: dec
horizon: 450.0                  # 226 epochs k = 0..225
seed: 10
monitoring: {mode: exact}       # the trigger (6.75) located by root finding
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
  coordination:
    mode: etc
    k_c: 0.2
    threshold: {kind: exp_decay, c0: 0.1, c1: 2.0, c2: 0.05}       # h(t), (6.81)
    delay_compensation: true
  dekf:
    period: 2.0
    V: 10.0                     # Table 6.1 as printed
    Q: [1.0e-3, 1.0e-3, 1.0e-4, 1.0e-4]
    substeps: 1                 # one prediction step of T_s = 2 s
    pi_self: 0.5
    mode: etc
    threshold: {kind: exp_decay, c0: 3.0, c1: 15.0, c2: 0.025}     # (6.80) in seconds
  trackers:
    - {p: [0.0, -50.0], attitude: [0.0], gamma: 5.497787144, x_hat: [-20.0, -15.0, -0.5, 0.5], P0: [250.0, 150.0, 0.5, 0.5]}
    - {p: [30.0, 20.0], attitude: [1.570796327], gamma: 4.712388980, x_hat: [30.0, -35.0, -0.5, 0.5], P0: [250.0, 200.0, 0.5, 0.5]}
    - {p: [0.0, 30.0], attitude: [-1.570796327], gamma: 4.319689899, x_hat: [30.0, 0.0, -0.5, 0.5], P0: [150.0, 150.0, 0.5, 0.5]}
  report: {tail: 100.0, after: 225.0, rate_after: 100.0, settle_xtilde: 3.0, settle_coord: 0.2}
