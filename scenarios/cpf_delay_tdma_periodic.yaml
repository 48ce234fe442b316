# The periodic twin of cpf_delay_tdma on the same network (spec 07 §12.2): a broadcast every
# second against one 3.5 s transmission per 20 s cycle (load 19.4). With newest_per_kind each
# slot carries the newest sample; with fifo the queue grows by 19 samples a cycle.
extends: cpf_delay_tdma.yaml
name: cpf_delay_tdma_periodic
description: periodic twin of cpf_delay_tdma (1 s broadcasts) on the same TDMA network
cpf:
  comm: {mode: periodic, period: 1.0}
sweep:
  grid:
    channel.queue.policy: [newest_per_kind, fifo]
