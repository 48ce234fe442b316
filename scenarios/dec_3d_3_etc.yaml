# Spec 06 §6.8.2, E3D-3 (thesis Table 6.2, Figs. 6.19-6.22): S3D-3 with event-triggered
# communication: the KLD-triggered DEKF with g(t) = 1.5 + 7.5 e^(-0.05 t) on D = KL(p || p-bar)
# (the author's 3-D script, 2 KL against 3 + 15 e^(-0.05 t)) and the path-parameter trigger with
# h(t) = 0.1 + 2 e^(-0.05 t) (6.81). Thesis-literal set: dec_3d_3_etc_thesis.yaml.
name: dec_3d_3_etc
description: three 3-D trackers, KLD-triggered DEKF, event-triggered coordination (E3D-3)
model: dec
horizon: 200.0                  # 101 epochs k = 0..100
seed: 10
monitoring: {mode: exact}       # the trigger (6.75) located by root finding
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
  coordination:
    mode: etc
    k_c: 0.2
    threshold: {kind: exp_decay, c0: 0.1, c1: 2.0, c2: 0.05}       # h(t), (6.81)
    delay_compensation: true
  dekf:
    period: 2.0
    V: 1.0                      # Table 6.2 "V = sigma = 1" (spec 06 A1)
    Q: [1.0e-3, 1.0e-3, 1.0e-3, 1.0e-4, 1.0e-4, 1.0e-4]
    substeps: 20
    pi_self: 0.5
    mode: etc
    threshold: {kind: exp_decay, c0: 1.5, c1: 7.5, c2: 0.05}       # g(t) on D (spec 06 A4)
  trackers:
    # attitude = Euler angles (phi, theta, psi), ZYX
    - {p: [55.0, -60.0, 25.0], attitude: [0.0, 0.0, 3.141592654], gamma: 5.497787144, x_hat: [-30.0, 12.0, -25.0, 0.2, 0.2, -0.1], P0: [100.0, 100.0, 100.0, 1.0, 1.0, 0.1]}
    - {p: [80.0, 35.0, -50.0], attitude: [-0.785398163, 0.0, 1.570796327], gamma: 4.712388980, x_hat: [20.0, -12.0, -21.0, 0.2, 0.2, -0.1], P0: [100.0, 100.0, 100.0, 1.0, 1.0, 0.1]}
    - {p: [-70.0, 75.0, -4.0], attitude: [0.0, 0.0, 0.0], gamma: 4.0, x_hat: [20.0, 20.0, -21.0, 0.2, 0.2, -0.1], P0: [200.0, 100.0, 100.0, 1.0, 1.0, 0.1]}
  report: {tail: 100.0, after: 100.0, rate_after: 100.0, settle_xtilde: 8.0, settle_coord: 0.2}
# DEKF broadcasts against the tail error as the KLD threshold scales by s = 0, 0.25, 0.5, 1, 2,
# 4 (c0 = 1.5 s, c1 = 7.5 s; s = 0 is the periodic DEKF), seeds 10-19.
sweep:
  zip:
    dec.dekf.threshold.c0: [0.0, 0.375, 0.75, 1.5, 3.0, 6.0]
    dec.dekf.threshold.c1: [0.0, 1.875, 3.75, 7.5, 15.0, 30.0]
  seeds: range(10, 20)
