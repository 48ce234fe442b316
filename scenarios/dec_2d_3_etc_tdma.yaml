# Spec 07 §12.4: E2D-3 (dec_2d_3_etc) over a 3-slot PSK520 TDMA network, 4 s slots (a 12 s
# cycle); dekf (512 bits) and coord (96 bits) are one 512-bit frame each, 1.284615 s on the air.
# Every DEKF pair arrives after its epoch's fusion (tau_f = 0): the replicas absorb it by
# propagation from the stamp (spec 06 §7). The KLD sweep block of dec_2d_3_etc is kept.
extends: dec_2d_3_etc.yaml
name: dec_2d_3_etc_tdma
description: E2D-3 over a 3-slot TDMA acoustic network (PSK 520 bit/s, 4 s slots)
channel:
  delay: {model: distance, speed: 1500.0}
  mac: {model: tdma, slot: 4.0, guard: 0.4, schedule: [1, 2, 3]}
  phy:
    bit_rate: 520.0
    preamble: 0.3
    frame: {max_payload_bits: 512, min_bits: 512, max_frames: 3}
    range_max: 150.0
