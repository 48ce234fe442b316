# Spec 05 §6.3, Sim 2-B (thesis Fig. 5.13): Sim 2-A with the targets' velocities estimated.
extends: slap_sim2_a.yaml
name: slap_sim2_b
description: Sim 2-B, two trackers pursue two targets, velocity estimated (Fig. 5.13)
slap:
  target_model: B
  # Beyond the thesis: the planner keeps v >= 0.1 m/s where a_v_max allows. A tracker at rest
  # cannot turn, and with a 12 s horizon one stopped facing away from the targets stays parked
  # while they drift past r* (seeds 5, 7, 9 without it; spec 05 §5.6's three starts all converge
  # to the parked plan). The trackers' own bound stays v >= 0 (Table 5.1). Sim 2-A, whose known
  # velocities keep the trackers moving, meets every bound without it.
  mpc: {min_speed: 0.1}
  # Beyond the thesis: each target's EKF starts as a Gaussian sum (3 x 3 Gauss-Hermite split of
  # the prior's position, weights from the innovation likelihoods, one EKF once one component is
  # left). Two ranges leave a target at one of two mirror points across the trackers' line, and
  # target 1's prior lies across it from the truth: the plain EKF takes the mirror point at its
  # first update and keeps it for about 240 s in seed 2 (PosErr 83 m at 100 s); the sum settles
  # on the truth within 20 s. Sim 2-A without min_speed parks a tracker after the changed
  # transient in 9 of 10 seeds, so it keeps the plain EKF.
  ekf: {gaussian_sum: {points: 3}}
  targets:
    - {start: [5.0, -5.0], depth: 5.0, prior: [-25.0, -20.0, -0.2, 0.75], prior_cov: [200.0, 200.0, 0.5, 0.5]}
    - {start: [0.0, 0.0], depth: 8.0, prior: [-8.0, 6.0, -0.2, 0.75], prior_cov: [200.0, 200.0, 0.5, 0.5]}
