# Four planar double integrators on the cycle 1-2-3-4-1, event-triggered consensus on position
# and velocity (the etcsim-double-integrator plug-in; install it first: pip install -e .).
name: double_integrator
description: four double integrators, relative threshold sigma ||z_i|| + eps
model: double_integrator
horizon: 20.0
seed: 0
graph:
  edges: [[1, 2], [2, 3], [3, 4], [4, 1]]
  directed: false
double_integrator:
  initial_positions: [[-4.0, 4.0], [5.0, 3.0], [4.0, -5.0], [-3.0, -4.0]]
  initial_velocities: [[1.0, 0.0], [0.0, -1.0], [-0.5, 0.5], [0.0, 0.0]]
  kp: 1.0
  kv: 1.5
  communication: etc
  threshold: {sigma: 0.05, eps: 0.01}
output:
  dt: 0.05
