# Chapter 1, Example 1.1: four single integrators on the path 1-2-3-4 (spec 02 §8.2).
name: rendezvous
description: Chapter 1 rendezvous, four single integrators, ETC with eps = 0.5
model: rendezvous
horizon: 10.0
seed: 0
graph:
  edges: [[1, 2], [2, 3], [3, 4]]
  directed: false
rendezvous:
  initial_positions: [[-4.0, 4.0], [5.0, 3.0], [4.0, -5.0], [-3.0, -4.0]]
  gain: 1.0
  communication: etc
  threshold: {kind: constant, value: 0.5}
output:
  dt: 0.01
