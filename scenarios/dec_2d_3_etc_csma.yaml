# Spec 07 §12.5: E2D-3 over non-persistent CSMA on the modem of dec_2d_3_etc_tdma: a random
# jitter of up to 2 s before the first sense, binary exponential back-off, 8 attempts. The delay
# has no bound, but with sparse ETC traffic the mean age is a few seconds.
extends: dec_2d_3_etc_tdma.yaml
name: dec_2d_3_etc_csma
description: E2D-3 over non-persistent CSMA (PSK 520 bit/s, jitter 2 s, BEB)
channel:
  mac:
    model: csma
    persistence: non_persistent
    jitter: 2.0
    backoff: {unit: 1.0, min_exp: 1, max_exp: 4, beb: true}
    max_attempts: 8
