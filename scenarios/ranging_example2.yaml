# Spec 04 §9.2 (thesis Table 4.2, Figs. 4.7-4.8): single-beacon navigation in 3-D; the vehicle
# measures its water-relative velocity u (noisy) and its range to the beacon every 0.1 s and
# estimates its position and the unknown constant current with an EKF and a KF-LTV.
name: ranging_example2
description: single-beacon navigation, 3-D, unknown current, EKF and KF-LTV (Example 2)
model: ranging
horizon: 300.0                  # ASSUMPTION (spec 04 §11 item 11)
graph:
  adjacency: [[0]]
output:
  dt: 0.1
ranging:
  problem: navigation
  period: 0.1
  tail: 100.0
  beacon: [0.0, 0.0, -50.0]
  start: [0.0, 0.0, 0.0]
  # lambda(t) = int_0^t u with u = [10 cos 0.2t, -10 sin 0.2t, 2 sin t - 0.3] m/s (4.65).
  displacement:
    kind: expression
    components: ["50*sin(0.2*t)", "50*(cos(0.2*t) - 1)", "2 - 2*cos(t) - 0.3*t"]
  current: [0.2, 0.3, -0.1]
  increments: velocity          # the last measured u_m held over each step (ASSUMPTION, §7.2)
  range_std: 0.5
  velocity_cov: [1.0e-4, 1.0e-4, 1.0e-4]
  prior: [10.0, -15.0, 5.0, 0.1, -0.1, 0.1]    # (p0, v_c); rho0 = p0 - s = (10, -15, 55)
  ekf:
    P0: [1.0e2, 1.0e2, 1.0e2, 0.1, 0.1, 0.1]       # ASSUMPTION (spec 04 §9.2)
    Q: [1.0e-4, 1.0e-4, 1.0e-4, 1.0e-5, 1.0e-5, 1.0e-5]
    R: 1.0
  kf_ltv:
    # z = (|rho0|^2, rho0'v_c, |v_c|^2, rho_x, rho_y, rho_z, v_c,x, v_c,y, v_c,z)
    P0: [1.0e6, 1.0e2, 1.0e-2, 1.0e2, 1.0e2, 1.0e2, 1.0e-2, 1.0e-2, 1.0e-2]
    Q: [1.0e-7, 1.0e-8, 1.0e-11, 1.0e-12, 1.0e-12, 1.0e-8, 1.0e-13, 1.0e-13, 1.0e-8]
    R: 100.0
