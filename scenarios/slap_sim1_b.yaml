# Spec 05 §6.2, Sim 1-B (thesis Fig. 5.11): as Sim 1-A with the target's velocity estimated
# (model B); prior velocity (-0.2, 0.75) m/s (Table 5.2, "-0, 2, 0, 75": spec 05 A10).
extends: slap_base.yaml
name: slap_sim1_b
description: Sim 1-B, one tracker pursues one target, velocity estimated (Fig. 5.11)
slap:
  target_model: B
  targets:
    - {start: [5.0, -5.0], depth: 5.0, prior: [-25.0, -20.0, -0.2, 0.75], prior_cov: [200.0, 200.0, 0.5, 0.5]}
