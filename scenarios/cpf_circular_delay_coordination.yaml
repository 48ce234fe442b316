# Mission B with the light coordination model (ideal path following, 3.19), for fast sweeps.
extends: cpf_circular_delay.yaml
name: cpf_circular_delay_coordination
description: coordination model (ideal path following) of Mission B, 2 s delays
model: coordination
horizon: 300.0
output:
  dt: 0.5
