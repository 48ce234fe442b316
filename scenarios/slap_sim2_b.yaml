# Spec 05 §6.3, Sim 2-B (thesis Fig. 5.13): Sim 2-A with the targets' velocities estimated.
extends: slap_sim2_a.yaml
name: slap_sim2_b
description: Sim 2-B, two trackers pursue two targets, velocity estimated (Fig. 5.13)
slap:
  target_model: B
  targets:
    - {start: [5.0, -5.0], depth: 5.0, prior: [-25.0, -20.0, -0.2, 0.75], prior_cov: [200.0, 200.0, 0.5, 0.5]}
    - {start: [0.0, 0.0], depth: 8.0, prior: [-8.0, 6.0, -0.2, 0.75], prior_cov: [200.0, 200.0, 0.5, 0.5]}
