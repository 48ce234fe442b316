# Thesis §2.4: UAV, ASV and AUV moving along x at v_d, ETC law (2.10)/(2.22) (spec 02 §8.3).
name: three_vehicles
description: UAV/ASV/AUV along a line with a common speed, ETC with eps = 0.1
model: consensus
horizon: 20.0
graph:
  edges: [[1, 2], [2, 3]]      # radio UAV-ASV, acoustic ASV-AUV
  directed: false
consensus:
  A: [[0]]
  B: [[1]]
  f: {kind: constant, value: [1.0]}   # the common speed v_d, also the estimators' model
  lipschitz: 0.0
  gains: {mode: reference, P: [[1.0]], tau: 1.0, c: 1.0}   # K = -1, c = k = 1
  law: etc_a
  threshold: {kind: constant, value: 0.1}
  initial_state: [[0.0], [10.0], [-5.0]]
output:
  dt: 0.01
