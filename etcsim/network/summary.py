r"""The ``network`` block of ``summary.json`` (spec 07 §10.1), read from the event rows of §6.2.

The block is ``{mac, totals, agents, kinds, delay_bound}``, computed from the rows alone plus
the scenario's ``phy`` (airtimes) and ``energy`` (powers):

* a **transmission** is a ``tx_start`` row: :math:`[t_{tx}, t_{tx} + T_{air}(B))` on its sender,
  :math:`T_{air}` recomputed from ``bits`` (`etcsim.network.phy.airtime`);
* a **reception** is a ``deliver``, ``stale`` or ``drop`` row at a logical receiver, with the
  interval :math:`[b_j - T_{air}, b_j)`: :math:`b_j` is the row's ``t_rx_end`` where the engine
  writes that column, else ``t - decode_time`` for ``deliver`` and ``stale``, ``t`` for the
  ``half_duplex`` and ``collision`` drops (decided at :math:`b_j`, M6). A ``range`` drop has no
  interval (the receiver is not in the hearing set); a loss-model drop, written at
  :math:`t_{tx}`, has one that only ``t_rx_end`` places (its :math:`\tau_{ij}` is in no other
  column), so such a row without it is an error;
* :math:`t_{first}` of a message follows the ``superseded`` rows (``by <seq>``): the sample
  instant of the oldest message it transitively replaced, else its own ``t_sent``.

Definitions (spec 07 §10.1): durations clipped to :math:`[0, t_{end}]`; statistics over empty
sets None; percentiles ``numpy.percentile(x, 95)`` (linear). Queue wait :math:`t_{tx} - t_{sent}`
over ``tx_start`` rows, age :math:`t_{recv} - t_{sent}` and staleness :math:`t_{recv} - t_{first}`
over ``deliver`` rows, energy

.. math::

    E_i = P_{tx} T^{tx}_i + P_{rx} T^{rx}_i + P_{idle}\,(t_{end} - T^{tx}_i - T^{rx}_i)

with :math:`T^{rx}_i` the union of every reception interval at ``i`` minus its transmissions
(`etcsim.network.energy.busy_times`). Receptions that leave no row (overheard by a node of the
hearing set that is no logical receiver, or still arriving at the horizon, M7) come in through
`network_summary`'s ``extra_receptions``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc

from etcsim.network.energy import EnergySpec, busy_times, node_energy
from etcsim.network.mac import TdmaSpec, owned_window_time
from etcsim.network.phy import PhySpec, airtime, on_air_bits

__all__ = [
    "LINK_DROP_FREE",
    "RX_END_COLUMN",
    "Reception",
    "Transmission",
    "network_summary",
    "receptions",
    "sweep_columns",
    "transmissions",
]

RX_END_COLUMN = "t_rx_end"
"""Optional float64 column: :math:`b_j`, the end of a reception interval, on ``deliver``,
``stale`` and ``drop`` rows (null for ``range`` drops); needed for loss-model drops."""

LINK_DROP_FREE = frozenset({"collision", "half_duplex"})
"""``drop`` reasons decided at :math:`b_j` by the medium (M6 3-4); any other is a link drop."""

_NETWORK_COLUMNS = ("t_tx", "bits", "queue")
_RECEIVER_KINDS = ("deliver", "stale", "drop")


@dataclass(frozen=True, slots=True)
class Transmission:
    """One transmission, a ``tx_start`` row (spec 07 §6.2), on the air over ``[t_tx, end)``.

    Parameters
    ----------
    agent : int
        The sender, 1-based.
    seq : int
        The message's sequence number.
    msg_kind : str
        The message kind.
    t_sent : float
        Sample instant of the content, in s.
    t_tx : float
        On-air start, in s.
    bits : int
        Its size ``B`` before framing.
    on_air_bits : int
        ``W(B)``, padding and overhead included.
    airtime : float
        ``T_air(B)``, in s.
    """

    agent: int
    seq: int
    msg_kind: str
    t_sent: float
    t_tx: float
    bits: int
    on_air_bits: int
    airtime: float

    @property
    def end(self) -> float:
        """End of the transmission ``t_tx + airtime``, in s."""
        return self.t_tx + self.airtime


@dataclass(frozen=True, slots=True)
class Reception:
    """One transmission's outcome at one logical receiver: a ``deliver``, ``stale`` or ``drop``
    row (spec 07 §4 M6, §6.2).

    Parameters
    ----------
    agent : int
        The receiver, 1-based.
    peer : int
        The sender, 1-based.
    seq : int
        The message's sequence number.
    msg_kind : str
        The message kind.
    outcome : {'deliver', 'stale', 'drop'}
        The row's kind.
    reason : str or None
        The drop reason (None for a ``deliver``; ``stale`` for a ``stale`` row).
    t : float
        The row's instant, in s.
    t_sent : float
        Sample instant of the content, in s.
    t_tx : float
        On-air start of the transmission, in s.
    interval : tuple of (float, float) or None
        ``[a_j, b_j)`` at the receiver; None for a ``range`` drop, and for a loss-model drop
        whose row has no ``t_rx_end``.
    """

    agent: int
    peer: int
    seq: int
    msg_kind: str
    outcome: str
    reason: str | None
    t: float
    t_sent: float
    t_tx: float
    interval: tuple[float, float] | None

    @property
    def lost(self) -> bool:
        """Whether the reception is a ``drop`` row."""
        return self.outcome == "drop"


def _read(events: pa.Table) -> dict[str, np.ndarray]:
    """The event columns as numpy arrays: nulls NaN (floats), -1 (integers), None (strings)."""
    missing = [name for name in _NETWORK_COLUMNS if name not in events.column_names]
    if missing:
        raise ValueError(
            f"expected the network columns {', '.join(_NETWORK_COLUMNS)} of a run with a MAC "
            f"(spec 07 §6.2), found no {', '.join(missing)}"
        )
    out: dict[str, np.ndarray] = {}
    floats = ("t", "t_sent", "t_tx") + (
        (RX_END_COLUMN,) if RX_END_COLUMN in events.column_names else ()
    )
    for name in floats:
        column = events.column(name).cast(pa.float64())
        out[name] = np.asarray(pc.fill_null(column, math.nan).to_numpy(), dtype=float)
    if RX_END_COLUMN not in out:
        out[RX_END_COLUMN] = np.full(events.num_rows, math.nan)
    for name in ("agent", "peer", "seq", "bits", "queue"):
        column = events.column(name).cast(pa.int64())
        out[name] = np.asarray(pc.fill_null(column, -1).to_numpy(), dtype=np.int64)
    for name in ("kind", "msg_kind", "reason"):
        out[name] = np.asarray(events.column(name).to_numpy(zero_copy_only=False), dtype=object)
    return out


class _Airtimes:
    """``T_air(B)`` and ``W(B)`` per size, each computed once."""

    def __init__(self, phy: PhySpec) -> None:
        self.phy = phy
        self._cache: dict[int, tuple[int, float]] = {}

    def __call__(self, bits: int) -> tuple[int, float]:
        hit = self._cache.get(bits)
        if hit is None:
            hit = self._cache[bits] = (on_air_bits(bits, self.phy.frame), airtime(bits, self.phy))
        return hit


def _transmissions(rows: dict[str, np.ndarray], air: _Airtimes) -> list[Transmission]:
    out = []
    for i in np.flatnonzero(rows["kind"] == "tx_start"):
        bits = int(rows["bits"][i])
        if bits < 0:
            raise ValueError(
                f"expected the bits of the tx_start row of agent {rows['agent'][i]} seq "
                f"{rows['seq'][i]} at t={rows['t'][i]!r}, found null"
            )
        w, t_air = air(bits)
        out.append(
            Transmission(
                agent=int(rows["agent"][i]),
                seq=int(rows["seq"][i]),
                msg_kind=str(rows["msg_kind"][i]),
                t_sent=float(rows["t_sent"][i]),
                t_tx=float(rows["t"][i]),
                bits=bits,
                on_air_bits=w,
                airtime=t_air,
            )
        )
    return out


def _receptions(
    rows: dict[str, np.ndarray], sent: Sequence[Transmission], phy: PhySpec
) -> list[Reception]:
    by_message = {(tx.agent, tx.seq): tx for tx in sent}
    out = []
    kind = rows["kind"]
    for i in np.flatnonzero(np.isin(kind, _RECEIVER_KINDS)):
        agent, peer, seq = int(rows["agent"][i]), int(rows["peer"][i]), int(rows["seq"][i])
        t, reason = float(rows["t"][i]), rows["reason"][i]
        tx = by_message.get((peer, seq))
        if tx is None:
            raise ValueError(
                f"expected a tx_start row of agent {peer} seq {seq} before its {kind[i]} row at "
                f"agent {agent}, t={t!r}, found none"
            )
        end = float(rows[RX_END_COLUMN][i])
        if math.isnan(end):
            if kind[i] in ("deliver", "stale"):
                end = t - phy.decode_time
            elif reason in LINK_DROP_FREE:
                end = t
        interval = None if reason == "range" or math.isnan(end) else (end - tx.airtime, end)
        out.append(
            Reception(
                agent=agent,
                peer=peer,
                seq=seq,
                msg_kind=str(rows["msg_kind"][i]),
                outcome=str(kind[i]),
                reason=None if reason is None else str(reason),
                t=t,
                t_sent=float(rows["t_sent"][i]),
                t_tx=tx.t_tx,
                interval=interval,
            )
        )
    return out


def transmissions(events: pa.Table, phy: PhySpec) -> list[Transmission]:
    """Every transmission of a run, in row order (its ``tx_start`` rows, spec 07 §6.2).

    Parameters
    ----------
    events : pyarrow.Table
        The event rows of a run with a MAC (``t_tx``, ``bits`` and ``queue`` columns).
    phy : PhySpec
        The modem, for airtimes and on-air bits.
    """
    return _transmissions(_read(events), _Airtimes(phy))


def receptions(events: pa.Table, phy: PhySpec) -> list[Reception]:
    """Every outcome at a logical receiver with its reception interval, in row order.

    The interval's end :math:`b_j` is ``t_rx_end`` where written, else ``t - decode_time``
    (``deliver``, ``stale``) or ``t`` (``half_duplex``, ``collision``); a ``range`` drop has
    none, nor does a loss-model drop without ``t_rx_end``.

    Parameters
    ----------
    events : pyarrow.Table
        The event rows of a run with a MAC.
    phy : PhySpec
        The modem, for airtimes and the decode time.
    """
    rows = _read(events)
    return _receptions(rows, _transmissions(rows, _Airtimes(phy)), phy)


def _first_samples(rows: dict[str, np.ndarray]) -> dict[tuple[int, int], float]:
    """``t_first`` of every message that replaced another, by (sender, seq) (spec 07 §6.1)."""
    kind, agent, seq, t_sent = rows["kind"], rows["agent"], rows["seq"], rows["t_sent"]
    own = {
        (int(agent[i]), int(seq[i])): float(t_sent[i]) for i in np.flatnonzero(kind == "broadcast")
    }
    first: dict[tuple[int, int], float] = {}
    for i in np.flatnonzero(kind == "superseded"):
        reason = rows["reason"][i]
        words = str(reason).split()
        if len(words) != 2 or words[0] != "by" or not words[1].lstrip("-").isdigit():
            raise ValueError(
                f"expected the reason 'by <seq>' on the superseded row of agent {agent[i]} seq "
                f"{seq[i]} at t={rows['t'][i]!r}, found {reason!r}"
            )
        sender, new = int(agent[i]), int(words[1])
        old = first.get((sender, int(seq[i])), float(t_sent[i]))
        first[(sender, new)] = min(old, own.get((sender, new), math.inf))
    return first


def _stats(name: str, values: Sequence[float]) -> dict[str, float | None]:
    """``<name>_mean``, ``_max`` and ``_p95`` (linear percentile), None over an empty set."""
    if not len(values):
        return {f"{name}_mean": None, f"{name}_max": None, f"{name}_p95": None}
    x = np.asarray(values, dtype=float)
    return {
        f"{name}_mean": float(x.mean()),
        f"{name}_max": float(x.max()),
        f"{name}_p95": float(np.percentile(x, 95)),
    }


def _clipped(a: float, b: float, t_end: float) -> float:
    return max(0.0, min(b, t_end) - max(a, 0.0))


def _ratio(num: float, den: float) -> float | None:
    return num / den if den > 0 else None


def _masks(rows: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The rows each count of spec 07 §10.1 counts, receiver-side ones first."""
    kind, reason = rows["kind"], rows["reason"]
    drop = kind == "drop"
    medium = np.array([r in LINK_DROP_FREE for r in reason], dtype=bool)
    return {
        "collisions": drop & (reason == "collision"),
        "half_duplex": drop & (reason == "half_duplex"),
        "link_drops": drop & ~medium,
        "superseded": kind == "superseded",
        "overflow": kind == "overflow",
        "mac_drops": kind == "mac_drop",
        "expired": (kind == "mac_drop") & (reason == "expired"),
        "backoffs": kind == "backoff",
    }


def _block(
    sent: Sequence[Transmission],
    delivered: Sequence[Reception],
    outcomes: int,
    counts: Mapping[str, int],
    bits_offered: int,
    queued_end: int,
    first: Mapping[tuple[int, int], float],
    t_end: float,
    logical_receivers: Mapping[int, int] | None,
    energy: Mapping[str, float],
) -> dict:
    """The keys of spec 07 §10.1's table, in its order, over the transmissions `sent` and the
    deliveries `delivered` of their messages; `outcomes` counts their receiver rows."""
    air = sum(_clipped(tx.t_tx, tx.end, t_end) for tx in sent)
    if logical_receivers is None:
        expected = outcomes
    else:
        expected = sum(logical_receivers.get(tx.agent, 0) for tx in sent)
    staleness = [r.t - first.get((r.peer, r.seq), r.t_sent) for r in delivered]
    return {
        "bits_offered": bits_offered,
        "bits_sent": sum(tx.bits for tx in sent),
        "bits_on_air": sum(tx.on_air_bits for tx in sent),
        "transmissions": len(sent),
        "airtime_s": air,
        "utilisation": air / t_end,
        "delivery_ratio": _ratio(len(delivered), expected),
        **counts,
        "queued_end": queued_end,
        **_stats("queue_wait", [tx.t_tx - tx.t_sent for tx in sent]),
        **_stats("age", [r.t - r.t_sent for r in delivered]),
        "staleness_max": max(staleness) if staleness else None,
        **energy,
    }


_AGENT_NAMES = {
    "utilisation": "duty_cycle",
    "collisions": "collisions_rx",
    "half_duplex": "half_duplex_rx",
    "link_drops": "link_drops_rx",
}
"""Keys of `_block` renamed in ``agents``: a sender's share of the air, the receiver's drops."""


def _kinds(
    rows: dict[str, np.ndarray],
    sent: Sequence[Transmission],
    delivered: Sequence[Reception],
    declared: Mapping[str, int],
    air: _Airtimes,
) -> dict[str, dict]:
    kind, msg_kind, bits = rows["kind"], rows["msg_kind"], rows["bits"]
    seen = {str(k) for k in msg_kind[(bits >= 0) & (msg_kind != None)]}  # noqa: E711
    out = {}
    for name in [*declared, *sorted(seen - set(declared))]:
        size = int(declared[name]) if name in declared else int(bits[msg_kind == name].max())
        w, t_air = air(size)
        ages = [r.t - r.t_sent for r in delivered if r.msg_kind == name]
        out[name] = {
            "bits": size,
            "on_air_bits": w,
            "airtime": t_air,
            "transmissions": sum(1 for tx in sent if tx.msg_kind == name),
            "superseded": int(np.sum((kind == "superseded") & (msg_kind == name))),
            "age_max": max(ages) if ages else None,
        }
    return out


def network_summary(
    events: pa.Table,
    t_end: float,
    n_agents: int,
    mac,
    phy: PhySpec,
    energy: EnergySpec,
    *,
    logical_receivers: Mapping[int, int] | None = None,
    kinds: Mapping[str, int] | None = None,
    delay_bound: float | None = None,
    extra_receptions: Mapping[int, Sequence[tuple[float, float]]] | None = None,
) -> dict:
    r"""The ``network`` block of ``summary.json`` (spec 07 §10.1) from a run's event rows.

    ``{mac, totals, agents, kinds, delay_bound}``: ``mac`` the model name; ``totals`` the keys
    of §10.1's table in its order; ``agents["<i>"]``, for every agent ``1..n_agents``, the same
    keys over its own messages, with ``duty_cycle`` for ``utilisation`` and the drops at it as
    receiver (``collisions_rx``, ``half_duplex_rx``, ``link_drops_rx``), its own energy, then
    ``queue_max`` and, with TDMA, ``slot_utilisation`` = airtime / owned window time in
    :math:`[0, t_{end}]` (None without a window); ``kinds["<kind>"]``: ``bits`` (``B``),
    ``on_air_bits`` (``W``), ``airtime`` (of one message), ``transmissions``, ``superseded``,
    ``age_max``.

    Parameters
    ----------
    events : pyarrow.Table
        The event rows of a run with a MAC (spec 07 §6.2: ``t``, ``kind``, ``agent``, ``peer``,
        ``seq``, ``t_sent``, ``msg_kind``, ``reason``, ``t_tx``, ``bits``, ``queue``; and
        ``t_rx_end``, which a run with loss-model drops needs).
    t_end : float
        End of the run, in s (> 0).
    n_agents : int
        Number of agents; agent ids are 1-based.
    mac : TdmaSpec or another ``channel.mac`` spec
        The MAC; its ``model`` names it, and a `TdmaSpec` adds ``slot_utilisation``.
    phy : PhySpec
        The modem: airtimes, on-air bits, decode time.
    energy : EnergySpec
        The modem powers.
    logical_receivers : Mapping of int to int, optional
        Logical receivers of each sender (1-based) per transmission, for the denominator of
        ``delivery_ratio``, transmissions x logical receivers. None: the outcome rows
        themselves (each transmission gives one ``deliver``, ``drop`` or ``stale`` row per
        logical receiver, M6), so a reception still arriving at the horizon counts in neither.
    kinds : Mapping of str to int, optional
        ``B`` of each kind the model declares, listed first in ``kinds`` even when never sent.
        A kind only in the rows takes the largest ``bits`` its rows carry.
    delay_bound : float, optional
        The worst-case age bound of spec 07 §11 (``inf`` for random access; None: none).
    extra_receptions : Mapping of int to sequence of (float, float), optional
        Reception intervals ``[a, b)`` at each node (1-based) that have no row: overheard by a
        node of the hearing set that is no logical receiver, or ending after the horizon. They
        count in the node's receive time only.

    Returns
    -------
    dict
        JSON-ready: ints, floats (``inf`` for an unbounded ``delay_bound``), None and strings.

    Raises
    ------
    ValueError
        When the network columns are missing, `t_end` is not > 0, a receiver row has no
        ``tx_start`` row, a ``superseded`` reason is not ``by <seq>``, or a loss-model drop has
        no ``t_rx_end``.
    """
    if not t_end > 0.0:
        raise ValueError(f"`t_end` must be > 0, found {t_end!r}")
    rows = _read(events)
    air = _Airtimes(phy)
    sent = _transmissions(rows, air)
    rx = _receptions(rows, sent, phy)
    for r in rx:
        if r.lost and r.interval is None and r.reason != "range":
            raise ValueError(
                f"expected column {RX_END_COLUMN} on the {r.reason} drop at agent {r.agent} of "
                f"agent {r.peer} seq {r.seq} (t_tx={r.t_tx!r}): its reception interval needs "
                "the link's propagation delay, found none"
            )
    first = _first_samples(rows)
    agent, queue, bits = rows["agent"], rows["queue"], rows["bits"]
    n = n_agents + 1

    # NOTE: per-agent counts by one bincount per mask, not one mask per agent (quadratic at
    # N = 1000); slot 0 collects ids outside 1..N.
    slot = np.where((agent >= 1) & (agent <= n_agents), agent, 0)
    masks = _masks(rows)
    per_agent = {name: np.bincount(slot[m], minlength=n) for name, m in masks.items()}
    offered = (rows["kind"] == "broadcast") & (bits >= 0)
    offered_bits = np.bincount(slot[offered], weights=bits[offered], minlength=n)
    # The queue column holds the sender's length after each of its rows; the last one is what
    # is left at the horizon.
    held = np.flatnonzero((queue >= 0) & (slot > 0))[::-1]
    ids, newest = np.unique(slot[held], return_index=True)
    queued_end = np.zeros(n, dtype=np.int64)
    queued_end[ids] = queue[held[newest]]
    queue_max = np.zeros(n, dtype=np.int64)
    np.maximum.at(queue_max, slot[held], queue[held])

    own: dict[int, list[Transmission]] = {i: [] for i in range(1, n)}
    for tx in sent:
        own.setdefault(tx.agent, []).append(tx)
    delivered = [r for r in rx if r.outcome == "deliver"]
    by_sender: dict[int, list[Reception]] = {}
    outcomes: dict[int, int] = {}
    heard: dict[int, list[tuple[float, float]]] = {
        i: list(v) for i, v in (extra_receptions or {}).items()
    }
    for r in rx:
        outcomes[r.peer] = outcomes.get(r.peer, 0) + 1
        if r.outcome == "deliver":
            by_sender.setdefault(r.peer, []).append(r)
        if r.interval is not None:
            heard.setdefault(r.agent, []).append(r.interval)

    agents: dict[str, dict] = {}
    energy_sum = dict.fromkeys(("energy_j", "energy_tx_j", "energy_rx_j", "energy_idle_j"), 0.0)
    for i in range(1, n):
        t_tx, t_rx = busy_times([(tx.t_tx, tx.end) for tx in own[i]], heard.get(i, ()), t_end)
        e = node_energy(t_tx, t_rx, t_end, energy)
        node = {
            "energy_j": e.total,
            "energy_tx_j": e.tx,
            "energy_rx_j": e.rx,
            "energy_idle_j": e.idle,
        }
        for key, value in node.items():
            energy_sum[key] += value
        block = _block(
            own[i],
            by_sender.get(i, []),
            outcomes.get(i, 0),
            {name: int(c[i]) for name, c in per_agent.items()},
            int(offered_bits[i]),
            int(queued_end[i]),
            first,
            t_end,
            logical_receivers,
            node,
        )
        block = {_AGENT_NAMES.get(k, k): v for k, v in block.items()}
        block["queue_max"] = int(queue_max[i])
        if isinstance(mac, TdmaSpec):
            block["slot_utilisation"] = _ratio(block["airtime_s"], owned_window_time(i, t_end, mac))
        agents[str(i)] = block

    totals = _block(
        sent,
        delivered,
        len(rx),
        {name: int(m.sum()) for name, m in masks.items()},
        int(bits[offered].sum()),
        int(queued_end.sum()),
        first,
        t_end,
        logical_receivers,
        energy_sum,
    )
    return {
        "mac": str(mac.model),
        "totals": totals,
        "agents": agents,
        "kinds": _kinds(rows, sent, delivered, kinds or {}, air),
        "delay_bound": None if delay_bound is None else float(delay_bound),
    }


def sweep_columns(network: dict) -> dict[str, float | int | None]:
    """The ``summary.parquet`` entries of a `network_summary` block (spec 07 §10.1): every
    ``totals`` entry as ``net_<key>``, then ``net_delay_bound``.

    Parameters
    ----------
    network : dict
        The block `network_summary` returns.
    """
    out = {f"net_{key}": value for key, value in network["totals"].items()}
    out["net_delay_bound"] = network["delay_bound"]
    return out
