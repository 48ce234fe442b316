# Thesis §2.7: six nonlinear agents on a balanced digraph, ETC with law (2.23) (spec 02 §8.1).
name: consensus_six_agents
description: six nonlinear agents, ETC law (2.23), reference gains, exact monitoring
model: consensus
horizon: 10.0
graph:
  # Fig. 2.5 (reconstructed, spec 02 §8.1.2); row i = receiver i.
  adjacency:
    - [0, 0, 0, 0, 0, 1]
    - [1, 0, 0, 0, 0, 1]
    - [0, 1, 0, 0, 1, 0]
    - [0, 0, 1, 0, 0, 0]
    - [0, 0, 1, 1, 0, 0]
    - [0, 1, 0, 0, 1, 0]
consensus:
  A: [[0, 1, 0, 0], [-2, -1, 2, 0], [0, 0, 0, 2], [1.95, 0, -1.95, 0]]
  B: [[0], [1], [0], [0]]
  f: {kind: sine, out_component: 4, in_component: 3, gain: -0.333}
  lipschitz: 0.333
  gains:
    mode: reference          # the author's CVX solution (spec 02 §5.3); c = tau / a(L)
    tau: 1125.7
    mu: 95.4558
    P:
      - [109.9174, -118.0489, 75.1311, -64.9442]
      - [-118.0489, 514.5727, 40.7710, 37.4653]
      - [75.1311, 40.7710, 113.9943, -37.1640]
      - [-64.9442, 37.4653, -37.1640, 66.8825]
  law: etc_a
  threshold: {kind: exp_decay, c0: 1.0e-3, c1: 5.0, c2: 1.0}
  initial_random: {seed: 5489, scales: [-5, 5, 5, 5, 5, 5]}
output:
  dt: 0.01
