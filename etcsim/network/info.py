r"""The ``network`` block of ``etcsim info`` (spec 07 §11.2): what a MAC does to a model's
messages, computed from the declarations alone (no run).

Per kind: its bits, frames, bits on the air, airtime and whether it fits (the frame count and,
with TDMA, the window :math:`L_s - g`). With TDMA: the cycle, the smallest slot and cycle that
carry every kind, the guard rule :math:`g \ge \tau_{\max}`, and per agent its owned slots,
:math:`G_i`, :math:`A_i` and the worst-case age :math:`\bar\Delta_i = G_i + A_i + \tau_{\max}
+ d_{dec}` of §11.1 (`etcsim.network.mac.tdma_delay_bound`). The load check compares each
agent's airtime demand of its periodic (or rate-bounded) kinds with its share of the medium.
Unbounded values are ``math.inf`` (``Infinity`` in JSON); undefined ones None.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping

from etcsim.network.mac import (
    EPS_T,
    TdmaSpec,
    cycle,
    owned_gap_max,
    owned_slots,
    tdma_delay_bound,
)
from etcsim.network.phy import PhySpec, airtime, frame_count, on_air_bits
from etcsim.network.sizes import MessageSpec

__all__ = ["agent_kinds", "network_info"]


def agent_kinds(
    agent: int, declared: Mapping[str, MessageSpec], senders: Iterable[int]
) -> list[str]:
    """The declared kinds that `agent` sends.

    Parameters
    ----------
    agent : int
        0-based agent id.
    declared : Mapping of str to MessageSpec
        The model's declared message kinds.
    senders : iterable of int
        The 0-based agents with an out-neighbour: the senders of a kind without ``senders``.
    """
    default = set(senders)
    return [
        kind
        for kind, spec in declared.items()
        if (agent in default if spec.senders is None else agent in spec.senders)
    ]


def network_info(
    mac,
    phy: PhySpec,
    policy: str,
    bits: Mapping[str, int],
    declared: Mapping[str, MessageSpec],
    senders: Iterable[int],
    tau_min: float,
    tau_max: float,
) -> dict:
    r"""The ``network`` block of ``etcsim info`` (spec 07 §11.2).

    Parameters
    ----------
    mac : TdmaSpec or object
        ``channel.mac``; anything but `TdmaSpec` is random access, whose delays are unbounded.
    phy : PhySpec
        The modem.
    policy : str
        ``channel.queue.policy``: the bound of §11.1 needs ``newest_per_kind``.
    bits : Mapping of str to int
        :math:`B` of every kind (`etcsim.network.sizes.message_bits`).
    declared : Mapping of str to MessageSpec
        The model's declared message kinds.
    senders : iterable of int
        The 0-based agents with an out-neighbour (the senders of a kind without ``senders``).
    tau_min, tau_max : float
        The smallest and largest propagation delay, in s (`tau_max` may be inf).

    Returns
    -------
    dict
        ``mac``, ``tau_max``, ``tau_min``, ``kinds``; with TDMA ``cycle``, ``min_slot``,
        ``min_cycle``, ``guard_ok``; ``agents`` (per 1-based agent: ``kinds``, and with TDMA
        ``owned_slots``, ``gap_max``, ``keys_airtime``, ``delay_bound``; with a periodic kind
        ``demand``, ``capacity``, ``load``); ``delay_bound`` (the largest, None when one is
        undefined, inf for random access).
    """
    tdma = isinstance(mac, TdmaSpec)
    window = mac.slot - mac.guard if tdma else math.inf
    air = {kind: airtime(b, phy) for kind, b in bits.items()}
    kinds = {}
    for kind, b in bits.items():
        frames = frame_count(b, phy.frame)
        fits = phy.frame.max_frames is None or frames <= phy.frame.max_frames
        kinds[kind] = {
            "bits": b,
            "frames": frames,
            "on_air_bits": on_air_bits(b, phy.frame),
            "airtime": air[kind],
            "fits": fits and air[kind] <= window + EPS_T,
        }
    report: dict = {"mac": mac.model, "tau_max": tau_max, "tau_min": tau_min, "kinds": kinds}
    guard_ok = False
    if tdma:
        min_slot = max(air.values(), default=0.0) + mac.guard
        guard_ok = mac.guard >= tau_max - EPS_T
        report |= {
            "cycle": cycle(mac),
            "min_slot": min_slot,
            "min_cycle": len(mac.schedule) * min_slot,
            "guard_ok": guard_ok,
        }
    senders = set(senders)
    sending = sorted(senders | {s for spec in declared.values() for s in spec.senders or ()})
    agents: dict[str, dict] = {}
    worst: float | None = math.inf if not tdma else None
    bounded = tdma
    for agent in sending:
        own = agent_kinds(agent, declared, senders)
        if not own:
            continue
        row: dict = {"kinds": own}
        keys_airtime = sum(declared[k].keys * air[k] for k in own)
        if tdma:
            slots = owned_slots(agent + 1, mac)
            bound = None
            if slots and policy == "newest_per_kind" and guard_ok:
                bound = tdma_delay_bound(agent + 1, mac, keys_airtime, tau_max, phy.decode_time)
            row |= {
                "owned_slots": list(slots),
                "gap_max": owned_gap_max(agent + 1, mac) if slots else None,
                "keys_airtime": keys_airtime,
                "delay_bound": bound,
            }
            if bound is None:
                bounded = False
            else:
                worst = bound if worst is None else max(worst, bound)
        rated = [k for k in own if (declared[k].period or declared[k].min_interval)]
        if rated:
            demand = sum(
                declared[k].keys * air[k] / (declared[k].period or declared[k].min_interval)
                for k in rated
            )
            capacity = len(owned_slots(agent + 1, mac)) * window / cycle(mac) if tdma else 1.0
            row |= {
                "demand": demand,
                "capacity": capacity,
                "load": demand / capacity if capacity > 0 else math.inf,
            }
        agents[str(agent + 1)] = row
    report["agents"] = agents
    report["delay_bound"] = worst if bounded or not tdma else None
    return report
