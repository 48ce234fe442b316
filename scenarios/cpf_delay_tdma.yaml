# Mission A over a 5-slot TDMA acoustic network: FSK 80 bit/s, one 256-bit frame per message,
# 4 s slots with 0.4 s guards, one slot per vehicle (spec 07 §12.1). A gamma message (96 bits)
# takes 3.5 s on the air; the worst-case age is 20 + 3.5 + 0.1 = 23.6 s (spec 07 §11.1).
extends: cpf_delay.yaml
name: cpf_delay_tdma
description: Mission A over a 5-slot TDMA acoustic network (FSK 80 bit/s, 4 s slots)
channel:
  delay: {model: distance, speed: 1500.0}
  mac: {model: tdma, slot: 4.0, guard: 0.4, schedule: [1, 2, 3, 4, 5]}
  phy:
    bit_rate: 80.0
    preamble: 0.3
    frame: {max_payload_bits: 256, min_bits: 256, max_frames: 1}
    range_max: 150.0
