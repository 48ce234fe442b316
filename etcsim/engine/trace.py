"""Append-only columnar logs of a run: the event log and the sampled signals.

Nothing here knows about simpy. Agent ids are stored 1-based, as in scenario files and the
thesis; ``peer`` is null where an event has none (a broadcast).
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Mapping

import numpy as np
import pyarrow as pa

from etcsim.engine.channel import Delivery, Drop, Message

__all__ = ["EVENT_KINDS", "Trace"]

EVENT_KINDS = ("broadcast", "deliver", "drop", "stale")

_EVENT_SCHEMA = pa.schema(
    [
        ("t", pa.float64()),
        ("kind", pa.string()),
        ("agent", pa.int32()),
        ("peer", pa.int32()),
        ("seq", pa.int64()),
        ("t_sent", pa.float64()),
        ("msg_kind", pa.string()),
        ("reason", pa.string()),
    ]
)


class Trace:
    """Collects events and signal samples during a run, then hands out Arrow tables."""

    def __init__(self) -> None:
        self._events: dict[str, list] = {name: [] for name in _EVENT_SCHEMA.names}
        self._signals: dict[int, list[tuple[np.ndarray, dict[str, np.ndarray]]]] = defaultdict(list)
        self.counters: dict[str, int] = defaultdict(int)
        self.violations: list[tuple[float, int, str, float]] = []
        self._records: list[tuple[float, int, str, Mapping[str, float | np.ndarray]]] = []

    def _event(self, t, kind, agent, peer, msg: Message, reason=None) -> None:
        ev = self._events
        ev["t"].append(float(t))
        ev["kind"].append(kind)
        ev["agent"].append(agent + 1)
        ev["peer"].append(None if peer is None else peer + 1)
        ev["seq"].append(msg.seq)
        ev["t_sent"].append(msg.t_sent)
        ev["msg_kind"].append(msg.kind)
        ev["reason"].append(reason)

    def broadcast(self, msg: Message) -> None:
        """Log one broadcast, whatever the number of receivers."""
        self._event(msg.t_sent, "broadcast", msg.src, None, msg)

    def deliver(self, delivery: Delivery) -> None:
        """Log the arrival of a message at one receiver."""
        self._event(delivery.t_recv, "deliver", delivery.dst, delivery.msg.src, delivery.msg)

    def drop(self, drop: Drop) -> None:
        """Log a message lost on one link, at its send time."""
        self._event(drop.msg.t_sent, "drop", drop.dst, drop.msg.src, drop.msg, drop.reason)

    def stale(self, delivery: Delivery) -> None:
        """Log a delivered message that the receiver policy discarded as stale."""
        self._event(delivery.t_recv, "stale", delivery.dst, delivery.msg.src, delivery.msg, "stale")

    def violation(self, agent: int, t: float, trigger: str, excess: float) -> None:
        """Record a check point where an exact trigger exceeded its invariant tolerance."""
        self.violations.append((float(t), agent, trigger, float(excess)))

    def record(self, agent: int, t: float, hook: str, values) -> None:
        """Keep the per-event values a hook returned in its ``Reset.record``."""
        self._records.append((float(t), agent, hook, values))

    def sample(self, agent: int, t: np.ndarray, columns: dict[str, np.ndarray]) -> None:
        """Record signal columns (each shape (k,) or (k, d)) of `agent` at times `t` (k,)."""
        if len(t):
            self._signals[agent].append((np.asarray(t, dtype=float), columns))

    def events_table(self) -> pa.Table:
        """The event log, in the order events happened."""
        return pa.table(self._events, schema=_EVENT_SCHEMA)

    def records_table(self) -> pa.Table:
        """Per-event records in the order they happened: t, agent, hook and the named values.

        A vector value becomes columns ``name_1 .. name_d``; a value some records lack is NaN.
        """
        rows = [
            {name: v for key, value in values.items() for name, v in _flatten(key, value)}
            for _, _, _, values in self._records
        ]
        names = list(dict.fromkeys(name for row in rows for name in row))
        data = {
            "t": pa.array([r[0] for r in self._records], pa.float64()),
            "agent": pa.array([r[1] + 1 for r in self._records], pa.int32()),
            "hook": pa.array([r[2] for r in self._records], pa.string()),
        }
        for name in names:
            data[name] = pa.array([row.get(name, np.nan) for row in rows], pa.float64())
        return pa.table(data)

    def signals_table(self) -> pa.Table:
        """Signals on the output grid, one row per (t, agent), sorted by t then agent.

        Vector signals become columns ``name_1 .. name_d``; a column some agents lack (an
        estimate of a neighbour they do not hear) is NaN in their rows.
        """
        if not self._signals:
            return pa.table({"t": pa.array([], pa.float64()), "agent": pa.array([], pa.int32())})
        chunks = []
        for agent in sorted(self._signals):
            for t, columns in self._signals[agent]:
                flat = {"t": t, "agent": np.full(len(t), agent + 1, dtype=np.int32)}
                for name, values in columns.items():
                    values = np.asarray(values, dtype=float)
                    if values.ndim == 1:
                        flat[name] = values
                    else:
                        for d in range(values.shape[1]):
                            flat[f"{name}_{d + 1}"] = values[:, d]
                chunks.append(flat)
        names = list(dict.fromkeys(name for flat in chunks for name in flat))
        total = sum(len(flat["t"]) for flat in chunks)
        data = {name: np.full(total, np.nan) for name in names}
        data["agent"] = np.zeros(total, dtype=np.int32)
        offset = 0
        for flat in chunks:
            k = len(flat["t"])
            for name, values in flat.items():
                data[name][offset : offset + k] = values
            offset += k
        order = np.lexsort((data["agent"], data["t"]))
        return pa.table({name: values[order] for name, values in data.items()})


def _flatten(name: str, value) -> list[tuple[str, float]]:
    """A record value as (column, float) pairs: a scalar as is, a vector as name_1 .. name_d."""
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        return [(name, float(arr))]
    return [(f"{name}_{d + 1}", float(v)) for d, v in enumerate(arr.ravel())]
