# Spec 06 §6.8.1, E2D-3 (thesis Table 6.1, Figs. 6.15-6.18): S2D-3 with event-triggered
# communication. A tracker broadcasts its corrected density when D = KL(p || p-bar) from the
# replica its neighbours hold reaches g(t) = 1.5 + 7.5 e^(-0.05 t) (the author's 3-D script, the
# spec's default in both dimensions; thesis-literal set: dec_2d_3_etc_thesis.yaml), and its path
# parameter when |gamma - gamma-hat| reaches h(t) = 0.1 + 2 e^(-0.05 t) (6.81).
name: dec_2d_3_etc
description: three 2-D trackers, KLD-triggered DEKF, event-triggered coordination (E2D-3)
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
# The headline chart: DEKF broadcasts against the tail error as the KLD threshold scales by
# s = 0, 0.25, 0.5, 1, 2, 4 (c0 = 1.5 s, c1 = 7.5 s; s = 0 is the periodic DEKF, U6), seeds 10-19.
sweep:
  zip:
    dec.dekf.threshold.c0: [0.0, 0.375, 0.75, 1.5, 3.0, 6.0]
    dec.dekf.threshold.c1: [0.0, 1.875, 3.75, 7.5, 15.0, 30.0]
  seeds: range(10, 20)
