# Spec 05 §6.2, Sim 1-A (thesis Fig. 5.10): one tracker, one target, velocity known.
extends: slap_base.yaml
name: slap_sim1_a
description: Sim 1-A, one tracker pursues one target, known velocity (Fig. 5.10)
