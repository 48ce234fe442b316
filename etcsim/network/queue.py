"""The transmit queue of one node (spec 07 §6.1): policies, capacity, expiry, supersession.

A broadcast is an enqueue at its instant; the MAC serves the head. The **key** of a message is
its kind and its addressee set (messages of different keys never replace each other).

* ``newest_per_kind`` (default): a message whose key is queued replaces the queued one **in its
  position** (a ``superseded`` event for the replaced one, reason ``by <seq>``); the new one
  carries ``t_first``, the sample instant of the oldest message it transitively replaced.
* ``fifo``: every message is queued and served in enqueue order.
* ``capacity``: an enqueue that would make the queue longer discards the arriving message
  (``drop_new``) or the head (``drop_oldest``), with an ``overflow`` event either way.
* ``max_age``: a head older than ``max_age`` (``t - t_sent``) when the MAC is about to use it
  is discarded (``mac_drop``, reason ``expired``) and the next one is considered.

The queue counts the messages waiting, not the one on the air (popped at ``tx_start``). Every
event carries the queue length after it, the ``queue`` column of spec 07 §6.2.

Life cycle per node: ``enqueue(item, t)`` at each broadcast; when the MAC has an opportunity at
``t``, ``head(t)`` (expires stale heads), then ``pop()`` if the head goes on the air.
"""

from __future__ import annotations

from collections.abc import Hashable, Iterator
from dataclasses import dataclass, replace
from typing import Any, Literal

from etcsim.config import config, param
from etcsim.network.mac import EPS_T

__all__ = ["QueueEvent", "QueueSpec", "Queued", "TransmitQueue"]


@config
class QueueSpec:
    """``channel.queue`` (spec 07 §6.1, Decisions 2): policy, capacity, expiry, refresh."""

    policy: Literal["newest_per_kind", "fifo"] = param(
        "newest_per_kind",
        doc="newest_per_kind: a message replaces the queued one of its key in place; "
        "fifo: every message queued",
    )
    capacity: int | None = param(None, doc="most messages waiting (none: unbounded)", ge=1)
    overflow: Literal["drop_new", "drop_oldest"] = param(
        "drop_new", doc="which message an enqueue beyond capacity discards"
    )
    max_age: float | None = param(
        None, doc="age t - t_sent beyond which a head is discarded, in s (none: never)", gt=0.0
    )
    refresh: Literal["sample", "transmit"] = param(
        "sample",
        doc="content sent: the trigger instant's (sample) or taken at the on-air start "
        "(transmit, needs the mechanism's hook)",
    )


@dataclass(frozen=True, slots=True)
class Queued:
    """One message waiting in a transmit queue (spec 07 §6.1).

    Parameters
    ----------
    message : Any
        The message itself, opaque to the queue.
    key : Hashable
        Its key: kind and addressee set, e.g. ``("command", (1,))`` or ``("gamma", None)``.
    seq : int
        The sender's sequence number of the message.
    t_sent : float
        Its sample instant (the header's time stamp), in s.
    t_first : float
        Sample instant of the oldest message it transitively replaced, else `t_sent`, in s.
    bits : int
        Its size ``B`` before framing.
    """

    message: Any
    key: Hashable
    seq: int
    t_sent: float
    t_first: float
    bits: int


@dataclass(frozen=True, slots=True)
class QueueEvent:
    """Something the queue did to a message (spec 07 §6.2's sender-side rows).

    Parameters
    ----------
    kind : {'superseded', 'overflow', 'mac_drop'}
        What happened.
    t : float
        When, in s: the enqueue instant, or the instant of the head's use.
    item : Queued
        The message it happened to: the replaced one, the discarded one.
    reason : str
        ``by <seq>``; ``drop_new`` or ``drop_oldest``; ``expired``.
    length : int
        The queue length after the event.
    """

    kind: Literal["superseded", "overflow", "mac_drop"]
    t: float
    item: Queued
    reason: str
    length: int


class TransmitQueue:
    """The transmit queue of one node under a `QueueSpec` (spec 07 §6.1).

    Parameters
    ----------
    spec : QueueSpec
        Policy, capacity, overflow rule and expiry.
    """

    def __init__(self, spec: QueueSpec) -> None:
        self.spec = spec
        self._items: list[Queued] = []

    def __len__(self) -> int:
        return len(self._items)

    def __iter__(self) -> Iterator[Queued]:
        return iter(tuple(self._items))

    @property
    def items(self) -> tuple[Queued, ...]:
        """The waiting messages, head first."""
        return tuple(self._items)

    def enqueue(self, item: Queued, t: float) -> list[QueueEvent]:
        """Queue `item`, broadcast at `t`; the events it causes, in order.

        Under ``newest_per_kind`` a queued message of the same key is replaced in its position
        and its ``t_first`` carried over; otherwise an enqueue beyond ``capacity`` discards the
        arriving message or the head.

        Parameters
        ----------
        item : Queued
            The new message.
        t : float
            The broadcast instant, in s.
        """
        items = self._items
        if self.spec.policy == "newest_per_kind":
            at = next((k for k, q in enumerate(items) if q.key == item.key), None)
            if at is not None:
                old = items[at]
                items[at] = replace(item, t_first=min(old.t_first, item.t_first))
                return [QueueEvent("superseded", t, old, f"by {item.seq}", len(items))]
        capacity = self.spec.capacity
        if capacity is not None and len(items) >= capacity:
            if self.spec.overflow == "drop_new":
                return [QueueEvent("overflow", t, item, "drop_new", len(items))]
            oldest = items.pop(0)
            items.append(item)
            return [QueueEvent("overflow", t, oldest, "drop_oldest", len(items))]
        items.append(item)
        return []

    def head(self, t: float) -> tuple[Queued | None, list[QueueEvent]]:
        """The message the MAC would use at `t`, after discarding expired heads.

        A head whose age ``t - t_sent`` exceeds ``max_age`` (by more than 1e-9 s) is removed
        with a ``mac_drop`` event, reason ``expired``, and the next one considered. The head
        stays queued: `pop` removes it when it goes on the air.

        Parameters
        ----------
        t : float
            The instant of the opportunity, in s.

        Returns
        -------
        tuple of (Queued or None, list of QueueEvent)
            The head (None when the queue is empty) and the expiry events, in order.
        """
        events = []
        max_age = self.spec.max_age
        items = self._items
        while items and max_age is not None and t - items[0].t_sent > max_age + EPS_T:
            expired = items.pop(0)
            events.append(QueueEvent("mac_drop", t, expired, "expired", len(items)))
        return (items[0] if items else None), events

    def pop(self) -> Queued:
        """Remove and return the head: it goes on the air.

        Raises
        ------
        IndexError
            When the queue is empty.
        """
        if not self._items:
            raise IndexError("pop from an empty transmit queue")
        return self._items.pop(0)
