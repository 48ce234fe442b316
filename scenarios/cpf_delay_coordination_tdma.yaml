# The coordination model of Mission A (Mission B's initial gammas, 300 s) over the TDMA network
# of cpf_delay_tdma, with a constant 0.1 s propagation delay (no positions) (spec 07 §12.3).
# The sweep runs the slot length; the worst-case age is 5 slot + 3.5 + 0.1 s.
extends: cpf_delay_coordination.yaml
name: cpf_delay_coordination_tdma
description: coordination model of Mission A over a 5-slot TDMA acoustic network (FSK 80 bit/s)
channel:
  delay: {model: constant, value: 0.1}
  mac: {model: tdma, slot: 4.0, guard: 0.4, schedule: [1, 2, 3, 4, 5]}
  phy:
    bit_rate: 80.0
    preamble: 0.3
    frame: {max_payload_bits: 256, min_bits: 256, max_frames: 1}
sweep:
  grid:
    channel.mac.slot: [4, 5, 6, 8, 12, 16]
