"""The network layer's pure building blocks (spec 07): numbers only, no simpy, no engine.

The engine's shared medium (`etcsim.engine.network`) is built from these modules:

* `sizes`: message kinds a model declares (`MessageSpec`) and their size in bits (§2);
* `phy`: framing, padding, airtime and the reference modem profiles (§3);
* `mac`: the ``channel.mac`` family and the TDMA slot arithmetic and age bound (§5.3, §11.1);
* `queue`: the transmit queue of one node, its policies and events (§6.1);
* `range_table`: range-dependent loss and the Mission 2012 preset (§7.1);
* `acoustic`: Thorp absorption, spreading, Wenz noise, BER and PER (§7.2);
* `energy`: modem energy from transmit and receive times (§10.1);
* `throughput`: the closed forms of random-access throughput (§9.2).

This package re-exports the closed forms the tests and users call (spec 07 §9.4).
"""

from etcsim.network.acoustic import ber, noise_psd, per, thorp, transmission_loss
from etcsim.network.mac import tdma_delay_bound
from etcsim.network.phy import airtime
from etcsim.network.sizes import MessageSpec
from etcsim.network.throughput import (
    aloha_pure,
    aloha_pure_finite,
    aloha_slotted,
    aloha_slotted_finite,
    csma_nonpersistent,
)

__all__ = [
    "MessageSpec",
    "airtime",
    "aloha_pure",
    "aloha_pure_finite",
    "aloha_slotted",
    "aloha_slotted_finite",
    "csma_nonpersistent",
    "ber",
    "noise_psd",
    "per",
    "tdma_delay_bound",
    "thorp",
    "transmission_loss",
]
