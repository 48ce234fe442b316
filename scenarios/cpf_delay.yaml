# Cooperative path following, thesis Ch. 3, Mission A (triangular formation on parallel lines)
# with a constant 2 s delay on every message (spec 03 §7.1-§7.2, §8.2).
name: cpf_delay
description: five unicycles with MPC path following, ETC coordination, 2 s delays (Mission A)
model: cpf                      # cpf (vehicles + MPC) | coordination (ideal path following, 3.19)
horizon: 81.0                   # [code] 405 MPC steps
seed: 0
graph:
  edges: [[1, 2], [2, 3], [3, 4], [4, 5]]   # [code]; Fig. 3.5 unreadable
  directed: false
channel:
  delay: {model: constant, value: 2.0}
monitoring: {mode: exact}       # exact (3.34) | sampled (Algorithm 3.1, Ts = tick)
output:
  dt: 0.2
cpf:
  tick: 0.2                     # MPC sampling interval delta
  v_d: 0.02
  vehicles:
    u_min: 0.2
    u_max: 2.0
    r_max: 0.2
    initial:                    # [code]
      - {x: -5.0,  y: -23.0, psi: 1.5707963268, gamma: 0.0}
      - {x: -10.0, y: -15.0, psi: 1.1780972451, gamma: 0.0}
      - {x: -15.0, y: -3.0,  psi: 0.7853981634, gamma: 0.0}
      - {x: -10.0, y: 12.0,  psi: -0.7853981634, gamma: 0.0}
      - {x: -6.0,  y: 30.0,  psi: -1.5707963268, gamma: 0.0}
  paths:
    type: line
    a: 50.0
    c: [0.0, 0.1, 0.2, 0.1, 0.0]
    c_sign: 1                   # -1 reproduces the author's code (apex forward)
    d: [-10.0, -5.0, 0.0, 5.0, 10.0]
  coordination: {k_c: 0.008, tanh_gain: 1.0}
  comm: {mode: etc}
  threshold: {kind: exp_decay, c0: 0.005, c1: 0.1, c2: 0.2}   # eta = c1 exp(-alpha t) + eps
  estimator_init: exact
  delay_compensation: true
  mpc:
    horizon: 2.0
    Q: [1.0, 1.0, 2.0]
    R: [2.0, 20.0]
    v_gamma_max: 0.05
    vc_prediction: predict
    contractive: instantaneous
  lyapunov:
    k1: [0.30, 0.33, 0.36, 0.39, 0.42]
    k2: 0.06
    k3: 0.09
