# Thesis Ch. 3, Mission B: circular formation on concentric circles, 2 s delays (spec 03 §7.3).
extends: cpf_delay.yaml
name: cpf_circular_delay
description: five unicycles on concentric circles, ETC coordination, 2 s delays (Mission B)
horizon: 201.0
cpf:
  vehicles:
    initial:                    # [code]
      - {x: 20.0, y: 0.0,   psi: 0.7853981634, gamma: 0.0}
      - {x: 25.0, y: -10.0, psi: 1.1780972451, gamma: -0.2}
      - {x: 35.0, y: -20.0, psi: 1.5707963268, gamma: -0.5}
      - {x: 42.0, y: -10.0, psi: 1.5707963268, gamma: 0.3}
      - {x: 48.0, y: 0.0,   psi: 1.5707963268, gamma: 0.5}
  paths: {type: circle, a: [30.0, 33.0, 36.0, 39.0, 42.0]}
