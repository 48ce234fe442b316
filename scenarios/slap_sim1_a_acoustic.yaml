# Beyond the thesis: Sim 1-A over an acoustic channel. Every message (report or command) is
# delayed uniformly in [0.5, 2.5] s and lost with probability 0.1; the fusion centre waits for
# the reports until 1.5 s after each sample, so about half miss the deadline (the EKF goes on
# without them), and commands reach the tracker late (it applies the element of its last plan
# for the current step).
extends: slap_base.yaml
name: slap_sim1_a_acoustic
description: Sim 1-A with 0.5-2.5 s delays, 10 % loss and a 1.5 s deadline
channel:
  delay: {model: uniform, low: 0.5, high: 2.5}
  loss: {model: bernoulli, p: 0.1}
slap:
  deadline: 1.5
