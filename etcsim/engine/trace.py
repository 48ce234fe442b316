"""Append-only columnar logs of a run: the event log, the sampled signals and estimates.

Nothing here knows about simpy. Agent ids are stored 1-based, as in scenario files and the
thesis; ``peer`` is null where an event has none (a broadcast).

The estimates (behaviour rule 13) are kept in long form, one row per (t, agent, neighbour), in
preallocated numpy chunks: their number is links times grid instants, so memory grows with the
rows alone, with neither a Python object per row nor a NaN for every pair that is no link.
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

# The key columns of the estimates table; ``estimate`` (a scalar) or ``estimate_1 .. _d`` follow.
_ESTIMATE_KEYS = ("t", "agent", "neighbour")


class _EstimateRows:
    """Rows (t, agent, neighbour, estimate) appended in blocks into chunks of `CHUNK` rows."""

    CHUNK = 1 << 16

    def __init__(self) -> None:
        self._chunks: list[dict[str, np.ndarray]] = []
        self._used = self.CHUNK  # rows filled in the last chunk; a full one opens the next
        self._shape: tuple[int, ...] | None = None
        self._table: pa.Table | None = None

    def _open(self) -> dict[str, np.ndarray]:
        size = self.CHUNK
        chunk = {
            "t": np.empty(size),
            "agent": np.empty(size, dtype=np.int32),
            "neighbour": np.empty(size, dtype=np.int32),
            "estimate": np.empty((size, *self._shape)),
        }
        self._chunks.append(chunk)
        self._used = 0
        return chunk

    def append(self, agent: int, t: np.ndarray, estimates: Mapping[int, np.ndarray]) -> None:
        """The rows of `estimates` {neighbour: (k,) or (k, d)} at times `t` (k,), 0-based ids."""
        if self._table is not None:
            raise RuntimeError("estimates appended after their table was made")
        k = len(t)
        values = np.stack([np.asarray(v, dtype=float) for v in estimates.values()])
        shape = values.shape[2:]
        if self._shape is None:
            self._shape = shape
        elif shape != self._shape:
            raise ValueError(
                f"estimates of agent {agent + 1} have shape {shape} per instant, "
                f"earlier ones {self._shape}"
            )
        block = {
            "t": np.tile(t, len(estimates)),
            "agent": agent + 1,
            "neighbour": np.repeat(np.fromiter(estimates, dtype=np.int32) + 1, k),
            "estimate": values.reshape(-1, *shape),
        }
        rows, done = len(block["t"]), 0
        while done < rows:
            chunk = self._chunks[-1] if self._used < self.CHUNK else self._open()
            take = min(rows - done, self.CHUNK - self._used)
            for name, column in block.items():
                part = column if np.isscalar(column) else column[done : done + take]
                chunk[name][self._used : self._used + take] = part
            self._used += take
            done += take

    def table(self) -> pa.Table:
        """Every row, sorted by t, agent and neighbour.

        The chunks are released column by column as the table is built, so the peak stays
        near one copy of the rows; the table is kept for later calls.
        """
        if self._table is None:
            self._table = self._build()
        return self._table

    def _build(self) -> pa.Table:
        if not self._chunks:
            kinds = (pa.float64(), pa.int32(), pa.int32())
            keys = zip(_ESTIMATE_KEYS, kinds, strict=True)
            return pa.table({name: pa.array([], kind) for name, kind in keys})
        chunks, self._chunks = self._chunks, []
        last = chunks[-1]
        names = tuple(last)
        for name in names:
            last[name] = last[name][: self._used]
        columns = {name: np.concatenate([chunk.pop(name) for chunk in chunks]) for name in names}
        order = np.lexsort((columns["neighbour"], columns["agent"], columns["t"]))
        data = {name: columns.pop(name)[order] for name in _ESTIMATE_KEYS}
        estimate = columns.pop("estimate")
        if estimate.ndim == 1:
            data["estimate"] = estimate[order]
        else:
            for d in range(estimate.shape[1]):
                data[f"estimate_{d + 1}"] = estimate[order, d]
        return pa.table(data)


class Trace:
    """Collects events, signal samples and estimates during a run, then hands out Arrow tables."""

    def __init__(self) -> None:
        self._events: dict[str, list] = {name: [] for name in _EVENT_SCHEMA.names}
        self._signals: dict[int, list[tuple[np.ndarray, dict[str, np.ndarray]]]] = defaultdict(list)
        self.counters: dict[str, int] = defaultdict(int)
        self.violations: list[tuple[float, int, str, float]] = []
        self._records: list[tuple[float, int, str, Mapping[str, float | np.ndarray]]] = []
        self._signals_table: pa.Table | None = None
        self._estimates = _EstimateRows()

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
        if self._signals_table is not None:
            raise RuntimeError("signals sampled after their table was made")
        if len(t):
            # Copies: a column is often a view of the whole sampled state, estimates included.
            owned = {name: np.array(values, dtype=float) for name, values in columns.items()}
            self._signals[agent].append((np.asarray(t, dtype=float), owned))

    def estimate(self, agent: int, t: np.ndarray, estimates: Mapping[int, np.ndarray]) -> None:
        """Record the estimates {neighbour: (k,) or (k, d)} `agent` holds at times `t` (k,)."""
        if len(t) and estimates:
            self._estimates.append(agent, np.asarray(t, dtype=float), estimates)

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

    def estimates_table(self) -> pa.Table:
        """Estimates on the output grid, one row per (t, agent, neighbour), sorted in that order.

        Columns t, agent, neighbour, then ``estimate`` or ``estimate_1 .. estimate_d``; only the
        keys when nothing was recorded. Once it is made, no estimate can be added.
        """
        return self._estimates.table()

    def signals_table(self) -> pa.Table:
        """Signals on the output grid, one row per (t, agent), sorted by t then agent.

        Vector signals become columns ``name_1 .. name_d``; a column some agents lack is NaN in
        their rows. The samples are released as the table is built, so the peak stays near one
        copy of the signals; the table is kept for later calls, and no sample can be added.
        """
        if self._signals_table is None:
            self._signals_table = self._build_signals()
        return self._signals_table

    def _build_signals(self) -> pa.Table:
        if not self._signals:
            return pa.table({"t": pa.array([], pa.float64()), "agent": pa.array([], pa.int32())})
        agents = sorted(self._signals)
        names = dict.fromkeys(("t", "agent"))
        total = 0
        for agent in agents:
            for t, columns in self._signals[agent]:
                total += len(t)
                for name, values in columns.items():
                    names.update(dict.fromkeys(_column_names(name, np.shape(values))))
        data = {name: np.full(total, np.nan) for name in names}
        data["agent"] = np.empty(total, dtype=np.int32)
        offset = 0
        for agent in agents:
            for t, columns in self._signals.pop(agent):
                rows = slice(offset, offset + len(t))
                data["t"][rows] = t
                data["agent"][rows] = agent + 1
                for name, values in columns.items():
                    values = np.asarray(values, dtype=float)
                    if values.ndim == 1:
                        data[name][rows] = values
                        continue
                    for d, column in enumerate(_column_names(name, values.shape)):
                        data[column][rows] = values[:, d]
                offset += len(t)
        order = np.lexsort((data["agent"], data["t"]))
        return pa.table({name: data.pop(name)[order] for name in names})


def _column_names(name: str, shape: tuple[int, ...]) -> list[str]:
    """Columns of a signal of `shape` (k,) or (k, d): `name`, or ``name_1 .. name_d``."""
    return [name] if len(shape) == 1 else [f"{name}_{d + 1}" for d in range(shape[1])]


def _flatten(name: str, value) -> list[tuple[str, float]]:
    """A record value as (column, float) pairs: a scalar as is, a vector as name_1 .. name_d."""
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        return [(name, float(arr))]
    return [(f"{name}_{d + 1}", float(v)) for d, v in enumerate(arr.ravel())]
