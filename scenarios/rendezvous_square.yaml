# Stress case (spec 02 §8.2): square initial positions make agents trigger at the same instants.
extends: rendezvous.yaml
name: rendezvous_square
description: rendezvous from a square, simultaneous triggers
rendezvous:
  initial_positions: [[-5.0, 5.0], [5.0, 5.0], [5.0, -5.0], [-5.0, -5.0]]
