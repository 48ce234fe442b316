# Beyond the thesis: E2D-3 over an acoustic-like channel. Every message is delayed uniformly in
# [0, 1] s and lost with probability 0.2; the fusion deadline is 0.5 s after each epoch, so some
# DEKF pairs are late (they reset the sender's replica, propagated open loop to the next epoch
# fused), some lost (the replicas disagree until the next event), and older coord messages are
# stale (the newest per sender applies, extrapolated from its time stamp).
name: dec_2d_3_etc_lossy
description: E2D-3 with 0-1 s delays, 20 % loss and a 0.5 s fusion deadline
model: dec
horizon: 450.0                  # 226 epochs k = 0..225
seed: 10
monitoring: {mode: exact}       # the trigger (6.75) located by root finding
channel:
  delay: {model: uniform, low: 0.0, high: 1.0}
  loss: {model: bernoulli, p: 0.2}
graph:
  edges: [[1, 2], [2, 3], [3, 1]]   # directed 3-cycle 1 -> 2 -> 3 -> 1 (spec 06 §1.4)
  directed: true
solver: {method: LSODA, rtol: 1.0e-6, atol: 1.0e-8, max_step: 0.05}
output:
  dt: 0.1
dec:
  target: {kind: expression, components: ["20*sin(0.01*t + pi)", "0.3*t"]}
  range_std: 0.5                # standard deviation (spec 06 A2)
  fusion_delay: 0.5             # the fusion deadline tau_f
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
    V: 0.1                      # 1/R with R = 10 m^2 (spec 06 A1; Table 6.1 prints 10)
    Q: [1.0e-3, 1.0e-3, 1.0e-4, 1.0e-4]
    substeps: 20                # 0.1 s prediction steps (spec 06 §5.2)
    pi_self: 0.5
    mode: etc
    threshold: {kind: exp_decay, c0: 1.5, c1: 7.5, c2: 0.05}       # g(t) on D (spec 06 A4)
  trackers:
    - {p: [0.0, -50.0], attitude: [0.0], gamma: 5.497787144, x_hat: [-20.0, -15.0, -0.5, 0.5], P0: [250.0, 150.0, 0.5, 0.5]}
    - {p: [30.0, 20.0], attitude: [1.570796327], gamma: 4.712388980, x_hat: [30.0, -35.0, -0.5, 0.5], P0: [250.0, 200.0, 0.5, 0.5]}
    - {p: [0.0, 30.0], attitude: [-1.570796327], gamma: 4.319689899, x_hat: [30.0, 0.0, -0.5, 0.5], P0: [150.0, 150.0, 0.5, 0.5]}
  report: {tail: 100.0, after: 225.0, rate_after: 100.0, settle_xtilde: 3.0, settle_coord: 0.2}
