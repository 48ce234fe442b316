# Seyboth et al. 2013 as the special case of §2.6 (2.64)-(2.65): average consensus, ETC-B, ZOH.
name: seyboth_average
description: scalar average consensus, law (2.61) with the ZOH estimator, r2 = (2.65)
model: consensus
horizon: 10.0
graph:
  edges: [[1, 2], [2, 3], [3, 4]]
  directed: false
consensus:
  A: [[0]]
  B: [[1]]
  f: {kind: zero}
  lipschitz: 0.0
  gains: {mode: reference, P: [[1.0]], tau: 0.5857864376269049, c: 1.0}   # tau = lambda_2(L)
  law: etc_b
  threshold: {kind: exp_decay, c0: 0.1, c1: 1.0, c2: 0.5}
  initial_state: [[4.0], [-1.0], [2.5], [-3.0]]
output:
  dt: 0.01
