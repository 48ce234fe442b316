# Spec 07 §9.2 (NET-SALOHA-1): the senders of traffic_aloha over slotted ALOHA, slots of one
# packet (1 s); the sweep's offered loads against the exact finite-N S_N (Roberts's G exp(-G)).
extends: traffic_aloha.yaml
name: traffic_slotted_aloha
description: 50 Poisson senders to one sink over slotted ALOHA, 1 s slots (NET-SALOHA-1)
channel:
  mac: {model: slotted_aloha, slot: 1.0}
