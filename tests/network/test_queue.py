"""The transmit queue (spec 07 §6.1): NET-Q-1..5 on the queue object alone."""

import numpy as np
import pytest

from etcsim.errors import ScenarioError
from etcsim.network.queue import Queued, QueueEvent, QueueSpec, TransmitQueue
from etcsim.scenario.typed import build


def message(kind: str, seq: int, t: float, to=None, bits: int = 96) -> Queued:
    """A queued message of `kind` to `to`, sampled at `t`; it carries its own name."""
    return Queued(f"{kind}{seq}", (kind, to), seq, t, t, bits)


def names(queue: TransmitQueue) -> list[str]:
    return [q.message for q in queue]


def test_net_q_1_a_newer_message_replaces_its_key_in_place():
    """NET-Q-1: a1 (t=0), b1 (t=1), a2 (t=2) -> [a2, b1]; a2.t_first = 0; a1 superseded at 2
    `by 3`."""
    queue = TransmitQueue(QueueSpec())
    assert queue.enqueue(message("a", 1, 0.0), 0.0) == []
    assert queue.enqueue(message("b", 2, 1.0), 1.0) == []
    events = queue.enqueue(message("a", 3, 2.0), 2.0)
    assert names(queue) == ["a3", "b2"]
    assert queue.items[0].t_first == 0.0 and queue.items[0].t_sent == 2.0
    assert events == [QueueEvent("superseded", 2.0, message("a", 1, 0.0), "by 3", 2)]


def test_t_first_is_carried_transitively():
    """§6.1: t_first is the sample instant of the oldest message replaced, through a chain."""
    queue = TransmitQueue(QueueSpec())
    for seq, t in enumerate((0.5, 1.5, 2.5), start=1):
        queue.enqueue(message("a", seq, t), t)
    (only,) = queue.items
    assert (only.seq, only.t_sent, only.t_first) == (3, 2.5, 0.5)


@pytest.mark.parametrize(
    ("overflow", "kept", "dropped"),
    [("drop_new", ["x1", "x2"], "x3"), ("drop_oldest", ["x2", "x3"], "x1")],
)
def test_net_q_2_fifo_capacity_drops_the_new_or_the_oldest(overflow, kept, dropped):
    """NET-Q-2: fifo, capacity 2, three enqueues: drop_new -> [1, 2] and a row for 3;
    drop_oldest -> [2, 3] and a row for 1."""
    queue = TransmitQueue(QueueSpec(policy="fifo", capacity=2, overflow=overflow))
    events = [e for seq in (1, 2, 3) for e in queue.enqueue(message("x", seq, seq), float(seq))]
    assert names(queue) == kept
    assert [(e.kind, e.t, e.item.message, e.reason, e.length) for e in events] == [
        ("overflow", 3.0, dropped, overflow, 2)
    ]


def test_a_replacement_does_not_overflow_a_full_queue():
    """§6.1: capacity counts after any replacement."""
    queue = TransmitQueue(QueueSpec(capacity=2))
    queue.enqueue(message("a", 1, 0.0), 0.0)
    queue.enqueue(message("b", 2, 0.0), 0.0)
    events = queue.enqueue(message("a", 3, 1.0), 1.0)
    assert [e.kind for e in events] == ["superseded"] and names(queue) == ["a3", "b2"]
    assert [e.kind for e in queue.enqueue(message("c", 4, 2.0), 2.0)] == ["overflow"]


def test_net_q_3_an_expired_head_is_dropped_at_the_opportunity():
    """NET-Q-3: max_age 5, enqueued at 0, first opportunity at 6 -> mac_drop `expired` at 6,
    nothing sent."""
    queue = TransmitQueue(QueueSpec(max_age=5.0))
    queue.enqueue(message("a", 1, 0.0), 0.0)
    head, events = queue.head(6.0)
    assert head is None and len(queue) == 0
    assert events == [QueueEvent("mac_drop", 6.0, message("a", 1, 0.0), "expired", 0)]


def test_expiry_considers_the_next_head_and_keeps_a_fresh_one():
    queue = TransmitQueue(QueueSpec(policy="fifo", max_age=5.0))
    for seq, t in ((1, 0.0), (2, 0.5), (3, 3.0)):
        queue.enqueue(message("a", seq, t), t)
    head, events = queue.head(5.0 + 0.5)  # seq 2 is exactly 5 s old: not expired
    assert [e.item.seq for e in events] == [1] and head.seq == 2
    assert queue.head(5.5 + 1e-10)[1] == []  # within the 1e-9 s tolerance
    assert queue.pop().seq == 2 and names(queue) == ["a3"]


def test_net_q_4_messages_to_different_addressees_are_both_kept():
    """NET-Q-4: two `command` messages to (1,) and (2,) have different keys."""
    queue = TransmitQueue(QueueSpec())
    assert queue.enqueue(message("command", 1, 0.0, to=(1,)), 0.0) == []
    assert queue.enqueue(message("command", 2, 0.0, to=(2,)), 0.0) == []
    assert names(queue) == ["command1", "command2"]


@pytest.mark.parametrize(
    "spec",
    [
        QueueSpec(),
        QueueSpec(policy="fifo", capacity=3, overflow="drop_new", max_age=2.0),
        QueueSpec(policy="fifo", capacity=2, overflow="drop_oldest"),
        QueueSpec(capacity=2, overflow="drop_oldest", max_age=1.5),
    ],
    ids=["newest", "fifo-drop-new-expiry", "fifo-drop-oldest", "newest-capped-expiry"],
)
def test_net_q_5_every_event_carries_the_replayed_queue_length(spec):
    """NET-Q-5: the length after each event equals the length replayed from the operations
    and events alone (+1 per enqueue without an event, -1 per expiry and per pop)."""
    rng = np.random.default_rng(5)
    queue, replayed, t, seq = TransmitQueue(spec), 0, 0.0, 0
    for _ in range(400):
        t += float(rng.exponential(0.3))
        if rng.random() < 0.6:
            seq += 1
            kind = "abc"[rng.integers(3)]
            events = queue.enqueue(message(kind, seq, t), t)
            # a replacement, a dropped arrival and a dropped head all leave the length as is
            replayed += not events
            for e in events:
                assert e.length == replayed and e.t == t
        else:
            head, events = queue.head(t)
            for e in events:
                replayed -= 1
                assert (e.kind, e.reason, e.length) == ("mac_drop", "expired", replayed)
            if head is not None:
                assert queue.pop() is head
                replayed -= 1
        assert len(queue) == replayed
        if spec.capacity is not None:
            assert len(queue) <= spec.capacity


def test_pop_of_an_empty_queue_is_an_error():
    with pytest.raises(IndexError, match="empty transmit queue"):
        TransmitQueue(QueueSpec()).pop()


@pytest.mark.parametrize(
    ("data", "key"),
    [
        ({"policy": "lifo"}, "policy"),
        ({"capacity": 0}, "capacity"),
        ({"overflow": "drop_all"}, "overflow"),
        ({"max_age": 0.0}, "max_age"),
        ({"refresh": "never"}, "refresh"),
    ],
)
def test_bad_queue_settings_are_refused_naming_the_key(data, key):
    with pytest.raises(ScenarioError, match=rf"channel\.queue\.{key}: expected"):
        build(QueueSpec, data, "f.yaml", "channel.queue")


def test_the_queue_defaults_follow_the_decisions():
    """Decisions 2 and 3: newest_per_kind and refresh `sample` by default."""
    spec = build(QueueSpec, {}, "f.yaml")
    assert (spec.policy, spec.capacity, spec.overflow, spec.max_age, spec.refresh) == (
        "newest_per_kind",
        None,
        "drop_new",
        None,
        "sample",
    )
