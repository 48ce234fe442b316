"""Append-only columnar logs of a run: the event log, the sampled signals and estimates.

Nothing here knows about simpy. Agent ids are stored 1-based, as in scenario files and the
thesis; ``peer`` is null where an event has none (a broadcast).

With a MAC (spec 07 §6.2) the event log has four more nullable columns, and only then:
``t_tx`` (on-air start of the transmission a row belongs to), ``bits`` (the message's size
``B``), ``queue`` (the sender's queue length after the row) and ``t_rx_end`` (the end
``b_j`` of the reception interval on ``deliver``, ``stale`` and ``drop`` rows, null for
``range`` drops), and the sender-side kinds of `NETWORK_KINDS`.

The estimates (behaviour rule 13) are kept in long form, one row per (t, agent, neighbour), in
preallocated numpy chunks: their number is links times grid instants, so memory grows with the
rows alone, with neither a Python object per row nor a NaN for every pair that is no link.
"""

from __future__ import annotations

import math
from array import array
from collections import defaultdict
from collections.abc import Mapping

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc

from etcsim.engine.channel import Delivery, Drop, Message

__all__ = ["EVENT_KINDS", "NETWORK_KINDS", "Trace"]

EVENT_KINDS = ("broadcast", "deliver", "drop", "stale")

NETWORK_KINDS = ("superseded", "overflow", "mac_drop", "backoff", "tx_start", "tx_end")
"""The event kinds only a run with a MAC writes (spec 07 §6.2)."""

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

_NETWORK_SCHEMA = pa.schema(
    [
        *_EVENT_SCHEMA,
        ("t_tx", pa.float64()),
        ("bits", pa.int64()),
        ("queue", pa.int32()),
        ("t_rx_end", pa.float64()),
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


class _EventRows:
    """The event log, one typed buffer per column: `array.array` for the numbers, codes into a
    list of distinct values for the strings (the kinds repeat on every row).

    A row costs its bytes, not a Python object per cell; a null is a 0 in a number buffer with
    its bit cleared in the column's validity, or code -1 in a string column.
    """

    _CODES = {pa.float64(): "d", pa.int64(): "q", pa.int32(): "i"}

    def __init__(self, schema: pa.Schema) -> None:
        self.schema = schema
        self.strings = {f.name for f in schema if pa.types.is_string(f.type)}
        self.values = {
            f.name: array("i" if f.name in self.strings else self._CODES[f.type]) for f in schema
        }
        self.valid = {f.name: bytearray() for f in schema if f.name not in self.strings}
        self.distinct: dict[str, dict[str, int]] = {name: {} for name in self.strings}
        self._table: pa.Table | None = None

    def append(self, row: tuple) -> None:
        """One row, its values in the schema's order (None for a null)."""
        if self._table is not None:
            raise RuntimeError("an event appended after the event table was made")
        for name, value in zip(self.schema.names, row, strict=True):
            if name in self.strings:
                codes = self.distinct[name]
                code = -1 if value is None else codes.setdefault(value, len(codes))
                self.values[name].append(code)
            else:
                self.valid[name].append(value is not None)
                self.values[name].append(0 if value is None else value)

    def table(self) -> pa.Table:
        """The log, made once: a column without nulls wraps its buffer, the others are built
        from theirs, each buffer released as its column is made."""
        if self._table is None:
            self._table = self._build()
        return self._table

    def _build(self) -> pa.Table:
        columns = {}
        for f in self.schema:
            buffer = self.values.pop(f.name)
            values = np.frombuffer(buffer, dtype=buffer.typecode)
            if f.name in self.strings:
                words = pa.array(list(self.distinct[f.name]), pa.string())
                columns[f.name] = pc.take(words, pa.array(values, mask=values < 0))
            else:
                valid = np.frombuffer(self.valid.pop(f.name), dtype=bool)
                mask = None if valid.all() else ~valid
                columns[f.name] = pa.array(values, f.type, mask=mask)
            del buffer, values
        return pa.table(columns, schema=self.schema)


class _RecordRows:
    """Per-event records as columns: t, agent and hook codes, and one float buffer per value
    column, a column's earlier rows NaN when it first appears and NaN in every row that lacks
    it. A record costs its numbers, not a dictionary of arrays (a DEKF epoch's 25 values held
    as its dictionary took ten times their bytes)."""

    def __init__(self) -> None:
        self.t, self.agent, self.hook = array("d"), array("i"), array("i")
        self.hooks: dict[str, int] = {}
        self.columns: dict[str, array] = {}
        self._table: pa.Table | None = None

    def append(self, t: float, agent: int, hook: str, values) -> None:
        """One record of 0-based `agent`: {name: scalar or vector} at `t`."""
        if self._table is not None:
            raise RuntimeError("a record appended after the records table was made")
        rows = len(self.t)
        self.t.append(t)
        self.agent.append(agent + 1)
        self.hook.append(self.hooks.setdefault(hook, len(self.hooks)))
        flat = dict(pair for key, value in values.items() for pair in _flatten(key, value))
        for name, column in self.columns.items():
            column.append(flat.pop(name, math.nan))
        for name, v in flat.items():
            column = self.columns[name] = array("d", [math.nan]) * rows
            column.append(v)

    def table(self) -> pa.Table:
        """Every record in the order they happened, made once (the table takes the buffers)."""
        if self._table is None:
            self._table = self._build()
        return self._table

    def _build(self) -> pa.Table:
        codes = np.frombuffer(self.hook, dtype=np.int32)
        data = {
            "t": pa.array(np.frombuffer(self.t), pa.float64()),
            "agent": pa.array(np.frombuffer(self.agent, dtype=np.int32), pa.int32()),
            "hook": pc.take(pa.array(list(self.hooks), pa.string()), pa.array(codes)),
        }
        while self.columns:
            name = next(iter(self.columns))
            data[name] = pa.array(np.frombuffer(self.columns.pop(name)), pa.float64())
        return pa.table(data)


class _SignalRows:
    """One agent's signal samples, appended in blocks into preallocated (rows, columns) chunks.

    A chunk holds the samples of one column layout, the signals' names and widths in the order
    the behaviour returned them; a block of another layout opens a new chunk. Memory grows with
    the rows alone, not with a dictionary of arrays per sampled segment (a segment of a few
    samples, as between 0.1 s coordination messages, made those ten times the rows' size).
    """

    CHUNK = 1 << 12

    def __init__(self) -> None:
        # (layout, times, values, rows used), layout = ((name, width or None), ...)
        self.chunks: list[list] = []

    def append(self, t: np.ndarray, columns: Mapping[str, np.ndarray]) -> None:
        """The block of `columns` {name: (k,) or (k, d)} at times `t` (k,)."""
        blocks = [np.asarray(v, dtype=float) for v in columns.values()]
        layout = tuple(
            (name, None if b.ndim == 1 else b.shape[1])
            for name, b in zip(columns, blocks, strict=True)
        )
        width = sum(1 if w is None else w for _, w in layout)
        k, done = len(t), 0
        flat = np.empty((k, width))
        col = 0
        for b in blocks:
            span = 1 if b.ndim == 1 else b.shape[1]
            flat[:, col : col + span] = b.reshape(k, span)
            col += span
        while done < k:
            last = self.chunks[-1] if self.chunks else None
            if last is None or last[0] != layout or last[3] == len(last[1]):
                last = [layout, np.empty(self.CHUNK), np.empty((self.CHUNK, width)), 0]
                self.chunks.append(last)
            used = last[3]
            take = min(k - done, len(last[1]) - used)
            last[1][used : used + take] = t[done : done + take]
            last[2][used : used + take] = flat[done : done + take]
            last[3] = used + take
            done += take


class Trace:
    """Collects events, signal samples and estimates during a run, then hands out Arrow tables.

    Parameters
    ----------
    network : bool
        Whether the run has a MAC: the event log then has the columns of spec 07 §6.2.
    """

    def __init__(self, network: bool = False) -> None:
        self.network = network
        self._schema = _NETWORK_SCHEMA if network else _EVENT_SCHEMA
        self._events = _EventRows(self._schema)
        self._signals: dict[int, _SignalRows] = defaultdict(_SignalRows)
        self.counters: dict[str, int] = defaultdict(int)
        self.violations: list[tuple[float, int, str, float]] = []
        self._records = _RecordRows()
        self._signals_table: pa.Table | None = None
        self._estimates = _EstimateRows()

    def _event(
        self,
        t,
        kind,
        agent,
        peer,
        msg: Message,
        reason=None,
        *,
        t_tx=None,
        bits=None,
        queue=None,
        t_rx_end=None,
    ) -> None:
        row = (
            float(t),
            kind,
            agent + 1,
            None if peer is None else peer + 1,
            msg.seq,
            msg.t_sent,
            msg.kind,
            reason,
        )
        self._events.append(row + (t_tx, bits, queue, t_rx_end) if self.network else row)

    def broadcast(self, msg: Message, queue: int | None = None) -> None:
        """Log one broadcast, whatever the number of receivers; with a MAC it is the enqueue,
        with the message's bits and the sender's queue length after it."""
        bits = msg.size_bits if self.network else None
        self._event(msg.t_sent, "broadcast", msg.src, None, msg, bits=bits, queue=queue)

    def deliver(self, delivery: Delivery) -> None:
        """Log the arrival of a message at one receiver."""
        d = delivery
        self._event(d.t_recv, "deliver", d.dst, d.msg.src, d.msg, t_tx=d.t_tx, t_rx_end=d.t_rx_end)

    def drop(self, drop: Drop) -> None:
        """Log a message lost on one link: at its send time, or at the instant the medium
        decided (`Drop.t_drop`)."""
        d = drop
        self._event(
            d.t_drop, "drop", d.dst, d.msg.src, d.msg, d.reason, t_tx=d.t_tx, t_rx_end=d.t_rx_end
        )

    def stale(self, delivery: Delivery) -> None:
        """Log a delivered message that the receiver policy discarded as stale."""
        d = delivery
        self._event(
            d.t_recv, "stale", d.dst, d.msg.src, d.msg, "stale", t_tx=d.t_tx, t_rx_end=d.t_rx_end
        )

    def sender(
        self,
        kind: str,
        t: float,
        msg: Message,
        *,
        reason: str | None = None,
        t_tx: float | None = None,
        queue: int | None = None,
    ) -> None:
        """Log a sender-side row of a run with a MAC (spec 07 §6.2): ``superseded``,
        ``overflow``, ``mac_drop``, ``backoff``, ``tx_start`` or ``tx_end`` of `msg` at `t`.

        ``bits`` is the message's size, except on ``backoff`` rows.
        """
        bits = None if kind == "backoff" else msg.size_bits
        self._event(t, kind, msg.src, None, msg, reason, t_tx=t_tx, bits=bits, queue=queue)

    def violation(self, agent: int, t: float, trigger: str, excess: float) -> None:
        """Record a check point where an exact trigger exceeded its invariant tolerance."""
        self.violations.append((float(t), agent, trigger, float(excess)))

    def record(self, agent: int, t: float, hook: str, values) -> None:
        """Keep the per-event values a hook returned in its ``Reset.record``."""
        self._records.append(float(t), agent, hook, values)

    def sample(self, agent: int, t: np.ndarray, columns: dict[str, np.ndarray]) -> None:
        """Record signal columns (each shape (k,) or (k, d)) of `agent` at times `t` (k,)."""
        if self._signals_table is not None:
            raise RuntimeError("signals sampled after their table was made")
        if len(t):
            # Copied into the agent's chunks: a column is often a view of the whole state.
            self._signals[agent].append(np.asarray(t, dtype=float), columns)

    def estimate(self, agent: int, t: np.ndarray, estimates: Mapping[int, np.ndarray]) -> None:
        """Record the estimates {neighbour: (k,) or (k, d)} `agent` holds at times `t` (k,)."""
        if len(t) and estimates:
            self._estimates.append(agent, np.asarray(t, dtype=float), estimates)

    def events_table(self) -> pa.Table:
        """The event log, in the order events happened."""
        return self._events.table()

    def records_table(self) -> pa.Table:
        """Per-event records in the order they happened: t, agent, hook and the named values.

        A vector value becomes columns ``name_1 .. name_d``; a value some records lack is NaN.
        """
        return self._records.table()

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
            for layout, _, _, used in self._signals[agent].chunks:
                total += used
                for name, width in layout:
                    names.update(dict.fromkeys(_layout_names(name, width)))
        data = {name: np.full(total, np.nan) for name in names}
        data["agent"] = np.empty(total, dtype=np.int32)
        offset = 0
        for agent in agents:
            chunks = self._signals.pop(agent).chunks
            while chunks:
                layout, t, values, used = chunks.pop(0)
                rows = slice(offset, offset + used)
                data["t"][rows] = t[:used]
                data["agent"][rows] = agent + 1
                col = 0
                for name, width in layout:
                    for column in _layout_names(name, width):
                        data[column][rows] = values[:used, col]
                        col += 1
                offset += used
        order = np.lexsort((data["agent"], data["t"]))
        return pa.table({name: data.pop(name)[order] for name in names})


def _layout_names(name: str, width: int | None) -> list[str]:
    """Columns of a signal of `width` None (a scalar) or d: `name`, or ``name_1 .. name_d``."""
    return [name] if width is None else [f"{name}_{d + 1}" for d in range(width)]


def _flatten(name: str, value) -> list[tuple[str, float]]:
    """A record value as (column, float) pairs: a scalar as is, a vector as name_1 .. name_d."""
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        return [(name, float(arr))]
    return [(f"{name}_{d + 1}", float(v)) for d, v in enumerate(arr.ravel())]
