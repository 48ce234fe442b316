# Mission A with the light coordination model (ideal path following, 3.19), for fast sweeps.
# Mission A's parameters start equal, so the coordination model takes Mission B's initial gammas
# (spec 03 §7.2); the vehicles' poses are unused.
extends: cpf_delay.yaml
name: cpf_delay_coordination
description: coordination model (ideal path following) of Mission A, 2 s delays
model: coordination
horizon: 300.0
output:
  dt: 0.5
cpf:
  vehicles:
    initial:
      - {x: -5.0,  y: -23.0, gamma: 0.0}
      - {x: -10.0, y: -15.0, gamma: -0.2}
      - {x: -15.0, y: -3.0,  gamma: -0.5}
      - {x: -10.0, y: 12.0,  gamma: 0.3}
      - {x: -6.0,  y: 30.0,  gamma: 0.5}
