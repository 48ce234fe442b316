# Spec 04 §9.1 (thesis Table 4.1, Figs. 4.5-4.6): a tracker on a cycloid-type path localises a
# slowly turning target from ranges every 0.1 s; EKF and KF-LTV on the constant-velocity model B.
name: ranging_example1
description: range-only target localisation, 2-D, model B, EKF and KF-LTV (Example 1)
model: ranging
horizon: 400.0
graph:
  adjacency: [[0]]
output:
  dt: 0.1
ranging:
  problem: target
  model: const_velocity
  period: 0.1
  tail: 100.0
  # Table 4.1 labels it "tracker velocity"; it is the position (spec 04 §9.1 erratum).
  tracker: {kind: expression, components: ["50*sin(0.1*t) + 0.4*t + 100", "-50*cos(0.1*t)"]}
  # Velocity varies slowly (period 628 s): deliberate mismatch with model B.
  target: {kind: expression, components: ["20*sin(0.01*t + pi)", "0.3*t"]}
  range_std: 0.5
  position_cov: [0.5, 0.5]     # read as a covariance in m^2 (spec 04 §11 item 10)
  prior: [-30.0, -60.0, 0.0, 0.0]
  ekf:
    P0: [1.0e3, 1.0e3, 1.0, 1.0]                   # ASSUMPTION (spec 04 §9.1)
    Q: [1.0e-4, 1.0e-4, 1.0e-5, 1.0e-5]            # "10e-6 diag(10, 10, 1, 1)"
    R: 1.0
  kf_ltv:
    # z = (|q0|^2, q0'v, |v|^2, q_x, q_y, v_x, v_y)
    P0: [1.0e4, 1.0e2, 1.0e-2, 1.0e2, 1.0e2, 1.0e-2, 1.0e-2]
    Q: [1.0e-9, 1.0e-10, 1.0e-11, 1.0e-10, 1.0e-10, 1.0e-9, 1.0e-9]
    R: 100.0
