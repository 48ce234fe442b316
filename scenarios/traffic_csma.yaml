# Spec 07 §9.2 (NET-CSMA-1): the senders of traffic_aloha over non-persistent CSMA with one
# attempt (a busy sense drops the message, so every arrival is one attempt and G is the offered
# load), a = tau / T = 0.1 between all pairs; the sweep runs G over 0.5, 1 and 2 and a over 0.1
# and 0.5 (the acoustic regime) against Kleinrock and Tobagi's S and spec 07's finite-N values.
extends: traffic_aloha.yaml
name: traffic_csma
description: 50 Poisson senders to one sink over non-persistent CSMA, a = 0.1 (NET-CSMA-1)
channel:
  delay: {model: constant, value: 0.1}
  mac: {model: csma, persistence: non_persistent, max_attempts: 1}
traffic:
  rate: 0.02                    # G = 1
sweep:
  grid:
    traffic.rate: [0.01, 0.02, 0.04]
    channel.delay.value: [0.1, 0.5]
