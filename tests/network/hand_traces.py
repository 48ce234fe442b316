"""The event rows of NET-TDMA-1 (spec 07 §9.1) written by hand, as the engine's medium logs them.

Three nodes on a line 750 m apart, tau_12 = tau_23 = 0.5 s and tau_13 = 1.0 s; 100 bit/s,
0.5 s preamble, 200-bit ``data`` messages (T_air = 2.5 s); TDMA slots of 4 s with a 1 s guard
owned by 1, 2, 3 (windows [4k, 4k + 3], cycle 12 s); horizon 20 s. Sends: agent 1 at 0 and 1.0,
agent 2 at 3.0 and 4.2, agent 3 at 2.0 and 5.0 (which supersedes its message of 2.0).
"""

from __future__ import annotations

import pyarrow as pa

from etcsim.network.mac import TdmaSpec
from etcsim.network.phy import PhySpec

T_END = 20.0
N_AGENTS = 3
BITS = 200
MAC = TdmaSpec(slot=4.0, guard=1.0, schedule=(1, 2, 3))
PHY = PhySpec(bit_rate=100.0, preamble=0.5, range_max=1500.0)

SCHEMA = pa.schema(
    [
        ("t", pa.float64()),
        ("kind", pa.string()),
        ("agent", pa.int32()),
        ("peer", pa.int32()),
        ("seq", pa.int64()),
        ("t_sent", pa.float64()),
        ("msg_kind", pa.string()),
        ("reason", pa.string()),
        ("t_tx", pa.float64()),
        ("bits", pa.int64()),
        ("queue", pa.int32()),
    ]
)

# (agent, seq, t_sent) -> on-air start, as the table of §9.1 gives it.
SENT = {(1, 1, 0.0): 0.0, (1, 2, 1.0): 12.0, (2, 1, 3.0): 4.0, (2, 2, 4.2): 16.0, (3, 2, 5.0): 8.0}
TAU = {(1, 2): 0.5, (2, 1): 0.5, (2, 3): 0.5, (3, 2): 0.5, (1, 3): 1.0, (3, 1): 1.0}


def sender_row(t, kind, agent, seq, t_sent, queue, *, reason=None, t_tx=None, bits=BITS):
    return dict(t=t, kind=kind, agent=agent, peer=None, seq=seq, t_sent=t_sent,
                msg_kind="data", reason=reason, t_tx=t_tx, bits=bits, queue=queue)  # fmt: skip


def receiver_row(t, kind, agent, peer, seq, t_sent, t_tx, reason=None):
    return dict(t=t, kind=kind, agent=agent, peer=peer, seq=seq, t_sent=t_sent,
                msg_kind="data", reason=reason, t_tx=t_tx, bits=None, queue=None)  # fmt: skip


def table(rows: list[dict], extra: dict[str, pa.DataType] | None = None) -> pa.Table:
    """`rows` sorted by time (stable), as a table of the §6.2 schema plus `extra` columns."""
    schema = SCHEMA
    for name, dtype in (extra or {}).items():
        schema = schema.append(pa.field(name, dtype))
    rows = sorted(rows, key=lambda r: r["t"])
    return pa.Table.from_pylist([{n: r.get(n) for n in schema.names} for r in rows], schema)


def net_tdma_1_rows() -> list[dict]:
    """Every row of NET-TDMA-1, unsorted: 6 broadcasts, 1 superseded, 5 tx_start / tx_end,
    10 deliveries (the receptions end at t_tx + tau + 2.5; no decode time)."""
    rows = [
        sender_row(0.0, "broadcast", 1, 1, 0.0, 1),
        sender_row(1.0, "broadcast", 1, 2, 1.0, 1),
        sender_row(2.0, "broadcast", 3, 1, 2.0, 1),
        sender_row(3.0, "broadcast", 2, 1, 3.0, 1),
        sender_row(4.2, "broadcast", 2, 2, 4.2, 1),
        sender_row(5.0, "broadcast", 3, 2, 5.0, 1),
        sender_row(5.0, "superseded", 3, 1, 2.0, 1, reason="by 2"),
    ]
    for (agent, seq, t_sent), t_tx in SENT.items():
        rows.append(sender_row(t_tx, "tx_start", agent, seq, t_sent, 0, t_tx=t_tx))
        rows.append(sender_row(t_tx + 2.5, "tx_end", agent, seq, t_sent, None, t_tx=t_tx))
        for receiver in (1, 2, 3):
            if receiver != agent:
                t = t_tx + TAU[(agent, receiver)] + 2.5
                rows.append(receiver_row(t, "deliver", receiver, agent, seq, t_sent, t_tx))
    return rows


def net_tdma_1() -> pa.Table:
    """The events table of NET-TDMA-1, in time order."""
    return table(net_tdma_1_rows())
