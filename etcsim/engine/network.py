r"""The shared medium (spec 07 §4-§6): transmit queues, TDMA, half duplex, collisions.

A run with ``channel.mac`` builds one `Medium` beside the agents. A broadcast is then an
enqueue into the sender's transmit queue (`etcsim.network.queue.TransmitQueue`); the node's MAC
decides when the queue head goes on the air; the medium carries each transmission to the nodes
that hear it and decides, at the end of each reception, whether it is delivered:

* **Hearing set** (§3.2): the nodes within ``phy.range_max`` of the sender at the on-air start
  :math:`t_{tx}` (every other node without a range), the positions taken from the behaviours'
  ``position(z)`` at :math:`t_{tx}`, as the ``distance`` delay model does without a MAC.
* **Draws** (§5.1): at :math:`t_{tx}`, for every node ``j`` of the hearing set in increasing id,
  a loss draw if ``j`` is a logical receiver, then the propagation delay :math:`\tau_{ij}` from
  the existing delay model of link ``(i, j)``, both on the link's existing stream. The
  reception interval is :math:`[a_j, b_j) = [t_{tx} + \tau_{ij}, t_{tx} + \tau_{ij} + T_{air})`.
* **Outcome at a logical receiver** (M6, first reason wins): out of range, ``drop`` reason
  ``range`` at :math:`t_{tx}`; lost by the link's loss model, ``drop`` with the model's name at
  :math:`t_{tx}` (the signal still occupies the air); at :math:`b_j`, ``half_duplex`` when the
  interval overlaps a transmission of ``j`` (M2), ``collision`` when it overlaps another
  reception at ``j``, decodable, overheard or lost (M3; with ``phy.capture`` it survives when
  its SIR reaches the threshold, M4); else ``deliver`` at :math:`b_j + d_{dec}` through the
  receiving agent's ordinary delivery path (stale policy included). Intervals overlap iff
  :math:`a_1 < b_2` and :math:`a_2 < b_1`, within `EPS_T`: touching intervals do not.
* **Carrier sense** (M5): `Medium.busy` and `Medium.idle_instant`, what a node senses.

The MAC of each node is a small process of `Wake` events at the ``NETWORK`` priority class
(`etcsim.engine.agent.Priority`, between late ticks and re-plans, M7), ordered by sender id.
TDMA (§5.3): at the start ``s_k`` of each slot it owns, and at the end of each of its own
transmissions (a burst), the owner puts the queue head on the air if it fits the slot's
window :math:`[s_k, s_k + L_s - g]`; a head that does not fit ends the burst for that slot.
With ``send: anytime`` a message that becomes ready while the owner is idle inside its window
starts at once if it fits. So a message enqueued at a slot start by any hook is sent in that
slot, and a delivery at ``t`` precedes a MAC decision at ``t``.

The rows of spec 07 §6.2 go to the trace (`etcsim.engine.trace.Trace` with ``network=True``).
Receptions that leave no row (overheard by a node that is no logical receiver, or still
arriving at the horizon) are kept for the energy of the summary (`Medium.unrecorded`).

The pure functions `delay_bounds`, `network_problems`, `load_problem` and `network_report`
serve validation, ``etcsim info`` and the summary (whose ``delay_bound`` is the report's).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping

import numpy as np
import pyarrow as pa

from etcsim.engine.agent import Priority, Wake
from etcsim.engine.channel import ChannelSpec, Delivery, Drop, Message
from etcsim.errors import SchedulingError
from etcsim.network.acoustic import AcousticLoss, received_level, sir_db
from etcsim.network.info import network_info
from etcsim.network.mac import (
    EPS_T,
    RANDOM_ACCESS,
    CsmaSpec,
    SlottedAlohaSpec,
    TdmaSpec,
    backoff_wait,
    fits,
    guard_problem,
    next_boundary,
    next_owned_slot,
    schedule_problem,
    slot_fit_problem,
    slot_start,
    window_end,
)
from etcsim.network.phy import airtime, check_phy, frames_problem, on_air_bits
from etcsim.network.queue import Queued, QueueEvent, TransmitQueue
from etcsim.network.range_table import RangeTableLoss
from etcsim.network.sizes import MessageSpec, check_sizes, message_bits
from etcsim.network.summary import network_summary

__all__ = [
    "Medium",
    "delay_bounds",
    "load_problem",
    "network_problems",
    "network_report",
]


# --- pure functions: bounds and validation ------------------------------------------------


def _model_bounds(delay, range_max: float | None) -> tuple[float, float]:
    """``(tau_min, tau_max)`` one delay model can produce (spec 07 §3.2), in s."""
    name = delay.model
    if name == "constant":
        return delay.value, delay.value
    if name == "uniform":
        return delay.low, delay.high
    if name == "distance":
        far = math.inf if range_max is None else range_max / delay.speed
        return delay.offset, delay.offset + far
    if name in ("exponential", "lognormal"):
        return delay.offset, math.inf
    if name == "empirical":
        return min(delay.samples), max(delay.samples)
    return 0.0, math.inf  # a plug-in's: nothing is known of it


def delay_bounds(channel: ChannelSpec) -> tuple[float, float, str]:
    r"""``(tau_min, tau_max, source)``: the smallest and largest propagation delay the delay
    models of `channel` can produce (spec 07 §3.2), and where :math:`\tau_{\max}` comes from.

    The default model and every per-link override count. ``constant``: its value;
    ``uniform``: low, high; ``distance``: offset, offset + ``range_max`` / speed (infinite
    without a range); ``exponential``, ``lognormal``: offset, infinity; ``empirical``: the
    smallest and largest sample; a plug-in: 0, infinity.

    Parameters
    ----------
    channel : ChannelSpec
        The channel.

    Returns
    -------
    tuple of (float, float, str)
        The bounds in s and the source of the largest, e.g. ``range_max / speed``.
    """
    models = [("channel.delay", channel.delay)]
    models += [(f"channel.links.{k}.delay", ln.delay) for k, ln in enumerate(channel.links)]
    tau_min, tau_max, source = math.inf, -math.inf, "channel.delay"
    for key, delay in models:
        if delay is None:
            continue
        low, high = _model_bounds(delay, channel.phy.range_max)
        tau_min = min(tau_min, low)
        if high > tau_max:
            tau_max = high
            source = "range_max / speed" if delay.model == "distance" else key
    return tau_min, tau_max, source


def _losses(channel: ChannelSpec):
    yield "channel.loss", channel.loss
    for k, ln in enumerate(channel.links):
        if ln.loss is not None:
            yield f"channel.links.{k}.loss", ln.loss


def _kind_bits(channel: ChannelSpec, declared: Mapping[str, MessageSpec]) -> dict[str, int]:
    """``B`` of every kind known before the run: the declared ones and those in ``sizes``."""
    kinds = [*declared, *(k for k in channel.sizes if k not in declared)]
    return {k: message_bits(k, declared, channel.encoding, channel.sizes, None) for k in kinds}


def network_problems(
    channel: ChannelSpec,
    n_agents: int,
    senders: Iterable[int],
    declared: Mapping[str, MessageSpec],
    has_positions: bool,
    model: str,
) -> tuple[list[tuple[str, str]], list[tuple[str, str]]]:
    """The network rules of spec 07 §13 that need the model or the MAC: ``(errors,
    violations)``, each a list of ``(key, message)`` with keys from the scenario's root.

    Violations are the checks ``channel.mac.on_violation: warn`` turns into warnings (the
    TDMA guard rule). Without a MAC only the loss models are checked (``range_table`` needs
    positions; ``acoustic`` needs a MAC); the other network keys are inert.

    Parameters
    ----------
    channel : ChannelSpec
        The channel.
    n_agents : int
        Number of agents.
    senders : iterable of int
        The 0-based agents that send (the model's declared senders, or every agent with an
        out-neighbour).
    declared : Mapping of str to MessageSpec
        The model's declared message kinds (empty when it declares none).
    has_positions : bool
        Whether the model's agents report positions.
    model : str
        The model's name, for the messages.
    """
    errors: list[tuple[str, str]] = []
    no_positions = f"found model {model!r} has none"
    for key, loss in _losses(channel):
        if isinstance(loss, RangeTableLoss | AcousticLoss) and not has_positions:
            errors.append(
                (key, f"expected a model with positions for {loss.model}, {no_positions}")
            )
        if isinstance(loss, AcousticLoss):
            if not channel.network:
                errors.append((key, "expected channel.mac for the acoustic loss model, found none"))
            elif channel.phy.acoustic is None:
                errors.append(
                    (key, "expected channel.phy.acoustic for the acoustic loss model, found none")
                )
    if not channel.network:
        return errors, []
    mac, phy = channel.mac, channel.phy
    errors += [(f"channel.{key}", message) for key, message in check_phy(phy, mac.model)]
    if errors:
        return errors, []
    for key, value in (("range_max", phy.range_max), ("acoustic", phy.acoustic)):
        if value is not None and not has_positions:
            errors.append(
                (f"channel.phy.{key}", f"expected a model with positions for {key}, {no_positions}")
            )
    for kind, message in check_sizes(channel.sizes, declared):
        errors.append((f"channel.sizes.{kind}", message))
    if channel.queue.refresh == "transmit" and not any(d.refresh for d in declared.values()):
        errors.append(
            (
                "channel.queue.refresh",
                f"expected sample (the {model} model refreshes none of its messages at "
                "transmission), found transmit",
            )
        )
    if errors:
        return errors, []
    bits = _kind_bits(channel, declared)
    for kind, b in bits.items():
        problem = frames_problem(kind, b, phy.frame)
        if problem is not None:
            return [("channel.phy.frame.max_frames", problem)], []
    violations = []
    if isinstance(mac, TdmaSpec):
        senders = sorted(senders)
        found = schedule_problem(mac, n_agents, senders)
        if found is not None:
            return [(f"channel.mac.{found[0]}", found[1])], []
        owners = {o - 1 for o in mac.schedule if o >= 1}
        sent = {
            kind: airtime(b, phy)
            for kind, b in bits.items()
            if kind not in declared
            or declared[kind].senders is None
            or owners & set(declared[kind].senders)
        }
        problem = slot_fit_problem(sent, mac)
        if problem is not None:
            return [("channel.mac.slot", problem)], []
        _, tau_max, source = delay_bounds(channel)
        problem = guard_problem(mac, tau_max, source)
        if problem is not None:
            violations.append(("channel.mac.guard", problem))
    elif isinstance(mac, SlottedAlohaSpec):
        problem = slot_fit_problem({kind: airtime(b, phy) for kind, b in bits.items()}, mac)
        if problem is not None:
            return [("channel.mac.slot", problem)], []
    return errors, violations


def network_report(
    channel: ChannelSpec, declared: Mapping[str, MessageSpec], senders: Iterable[int]
) -> dict:
    """The ``network`` block of ``etcsim info`` for `channel` (spec 07 §11.2,
    `etcsim.network.info.network_info`): the declared kinds sized and the propagation delay
    bounds taken from the channel.

    Parameters
    ----------
    channel : ChannelSpec
        The channel, with a MAC.
    declared : Mapping of str to MessageSpec
        The model's declared message kinds.
    senders : iterable of int
        The 0-based agents with an out-neighbour (the senders of a kind without ``senders``).
    """
    tau_min, tau_max, _ = delay_bounds(channel)
    bits = {k: message_bits(k, declared, channel.encoding, channel.sizes, None) for k in declared}
    policy = channel.queue.policy
    return network_info(channel.mac, channel.phy, policy, bits, declared, senders, tau_min, tau_max)


def load_problem(
    channel: ChannelSpec, declared: Mapping[str, MessageSpec], senders: Iterable[int]
) -> str | None:
    """The load check of spec 07 §11.2 as one line: the agent whose airtime demand (its kinds
    with a ``period`` or ``min_interval``) most exceeds its share of the medium, or None when
    every agent's fits (load <= 1) or nothing declares a rate.

    What an overload means is said with the queue policy: ``fifo`` queues grow,
    ``newest_per_kind`` supersedes a fraction 1 - 1/load; a demand from a ``min_interval`` kind
    is a worst case.
    """
    mac, policy = channel.mac, channel.queue.policy
    block = network_report(channel, declared, senders)
    rows = {i: row for i, row in block["agents"].items() if "load" in row}
    if not rows:
        return None
    if isinstance(mac, RANDOM_ACCESS):  # one shared medium: the demands add up against 1
        demand = sum(row["demand"] for row in rows.values())
        who, load, capacity = "the agents together", demand, 1.0
        kinds = [k for row in rows.values() for k in row["kinds"]]
    else:
        agent, row = max(rows.items(), key=lambda item: item[1]["load"])
        who, load, capacity = f"agent {agent}", row["load"], row["capacity"]
        demand, kinds = row["demand"], row["kinds"]
    if load <= 1.0:
        return None
    worst = any(declared[k].period is None and declared[k].min_interval for k in kinds)
    fate = (
        "queues grow" if policy == "fifo" else f"{1 - 1 / load:.3g} of the messages are superseded"
    )
    return (
        f"expected the messages to fit the MAC, found {who} offering {demand:.3g} s of "
        f"airtime per s against a capacity of {capacity:.3g} "
        f"(load {load:.3g}{', in the worst case' if worst else ''}): {fate}"
    )


# --- the medium ---------------------------------------------------------------------------


class _Reception:
    """One transmission's signal at one node of its hearing set, ``[a, b)``."""

    __slots__ = ("a", "b", "dst", "level", "logical", "msg", "t_tx")

    def __init__(self, msg, dst, t_tx, a, b, logical, level) -> None:
        self.msg, self.dst, self.t_tx, self.a, self.b = msg, dst, t_tx, a, b
        self.logical, self.level = logical, level


class _Node:
    """The medium's state of one node: its MAC, its transmissions and receptions."""

    __slots__ = (
        "attempts",
        "burst_over",
        "kicked",
        "on_air",
        "pending",
        "queue",
        "rx",
        "slot",
        "tx",
    )

    def __init__(self, queue: TransmitQueue) -> None:
        self.queue = queue
        self.pending = False  # random access: an attempt of the head is scheduled
        self.attempts = 0  # CSMA: busy senses of the head so far
        self.slot: int | None = None  # the owned TDMA slot begun last
        self.burst_over = False  # a head did not fit: no more sends in this slot
        self.kicked = False  # an `anytime` opportunity is scheduled now
        self.on_air: tuple[Message, float, float] | None = None
        self.tx: list[tuple[float, float]] = []  # recent own transmissions
        self.rx: list[_Reception] = []  # recent signals arriving here


class Medium:
    """The shared half-duplex medium of one run with a MAC (spec 07 §4-§6).

    Life cycle: the `Simulation` builds it after its agents and calls `start` before running
    (the MAC's first opportunities); each broadcast goes through `bits` (the message's size)
    and `enqueue`; at the end the runner asks for `summary`. Same-instant order: every MAC
    action is a `Wake` at the ``NETWORK`` class of its node; reception ends are decided at the
    ``DELIVERY`` class of the receiver (see the module docstring).

    Parameters
    ----------
    sim : Simulation
        The run: clock, agents (their positions), channel (link streams), trace.
    spec : ChannelSpec
        The channel, with a MAC.
    declared : Mapping of str to MessageSpec
        The model's declared message kinds (spec 07 §2.1); empty when it declares none.
    rngs : Mapping of int to numpy.random.Generator
        The MAC stream of each node (`SeedTree.mac_rng`, spec 07 §5.1): jitter, back-off,
        the p coin.
    """

    def __init__(
        self,
        sim,
        spec: ChannelSpec,
        declared: Mapping[str, MessageSpec],
        rngs: Mapping[int, np.random.Generator],
    ) -> None:
        if not spec.network:
            raise ValueError("a Medium needs a channel with a MAC, found mac model none")
        self.sim, self.env, self.spec = sim, sim.env, spec
        self.mac, self.phy = spec.mac, spec.phy
        self.declared = dict(declared)
        self._nodes = {i: _Node(TransmitQueue(spec.queue)) for i in sorted(sim.agents)}
        self._rng = rngs
        self._ids = tuple(self._nodes)
        topology = sim.topology  # the initial one: the senders of undeclared kinds
        self._n_agents = topology.n
        self._senders = [i for i in range(topology.n) if len(topology.out_neighbours(i))]
        self._bits: dict[tuple[str, int], int] = {}
        self._airtimes: dict[int, tuple[int, float]] = {}
        self._longest = 0.0  # the longest airtime so far: how far back an overlap can reach
        self._overheard: dict[int, list[tuple[float, float]]] = {}
        self._awaiting: dict[int, _Reception] = {}  # logical receptions with no row yet
        delays = [spec.delay, *(ln.delay for ln in spec.links if ln.delay is not None)]
        self._needs_positions = (
            spec.phy.range_max is not None
            or spec.phy.acoustic is not None
            or any(d.model == "distance" for d in delays)
            or any(isinstance(loss, RangeTableLoss | AcousticLoss) for _, loss in _losses(spec))
        )

    # --- sizes and the enqueue ------------------------------------------------------------

    def bits(self, src: int, kind: str, size_bits: int) -> int:
        """Size ``B`` in bits of a message of `kind` that agent `src` (0-based) sends
        (spec 07 §2.1: ``channel.sizes``, the declaration, else `size_bits`).

        Parameters
        ----------
        src : int
            The sender, 0-based.
        kind : str
            The message kind.
        size_bits : int
            ``Outgoing.size_bits``: the size of a kind neither declared nor in ``sizes``.

        Raises
        ------
        SchedulingError
            The first time a kind cannot be one packet, or does not fit a TDMA slot.
        """
        key = (kind, size_bits)
        b = self._bits.get(key)
        if b is None:
            b = message_bits(kind, self.declared, self.spec.encoding, self.spec.sizes, size_bits)
            problem = frames_problem(kind, b, self.phy.frame)
            if problem is None and isinstance(self.mac, TdmaSpec | SlottedAlohaSpec):
                problem = slot_fit_problem({kind: self._air(b)[1]}, self.mac)
            if problem is not None:
                raise SchedulingError(
                    f"agent {src + 1} sent {kind!r} at t={self.env.now!r} s: channel: {problem}"
                )
            self._bits[key] = b
        return b

    def enqueue(self, msg: Message, receivers: Iterable[int], to: Iterable[int] | None) -> None:
        """Queue `msg`, broadcast now, and write its ``broadcast`` row (spec 07 §6).

        Parameters
        ----------
        msg : Message
            The message, its ``size_bits`` the size ``B``.
        receivers : iterable of int
            Its logical receivers, 0-based, fixed here (M1).
        to : iterable of int or None
            Its addressee set (None: every out-neighbour), part of its queue key.
        """
        src = msg.src
        node = self._nodes[src]
        key = (msg.kind, None if to is None else tuple(sorted(to)))
        logical = tuple(int(j) for j in receivers)
        item = Queued((msg, logical), key, msg.seq, msg.t_sent, msg.t_sent, msg.size_bits)
        events = node.queue.enqueue(item, msg.t_sent)
        self.sim.trace.broadcast(msg, queue=len(node.queue))
        self._log(events)
        if getattr(self.mac, "send", None) == "anytime" and node.on_air is None:
            self._kick(src)
        elif isinstance(self.mac, RANDOM_ACCESS):
            self._ready(src)

    def _log(self, events: Iterable[QueueEvent]) -> None:
        trace = self.sim.trace
        for ev in events:
            msg = ev.item.message[0]
            trace.sender(ev.kind, ev.t, msg, reason=ev.reason, queue=ev.length)

    def _air(self, bits: int) -> tuple[int, float]:
        """``(W(B), T_air(B))``, each size computed once."""
        hit = self._airtimes.get(bits)
        if hit is None:
            hit = self._airtimes[bits] = (
                on_air_bits(bits, self.phy.frame),
                airtime(bits, self.phy),
            )
        return hit

    # --- the MAC: TDMA --------------------------------------------------------------------

    def start(self) -> None:
        """Schedule each slot owner's first slot (TDMA, spec 07 §5.3)."""
        if isinstance(self.mac, TdmaSpec):
            owners = sorted({o - 1 for o in self.mac.schedule if o - 1 in self._nodes})
            for i in owners:
                self._next_slot(i, next_owned_slot(i + 1, self.env.now, self.mac))

    def _at(self, t: float, node: int, action: Callable[[], None], klass=Priority.NETWORK) -> None:
        """Run `action` at `t` in class `klass` of `node`."""
        event = Wake(self.env)
        event.callbacks.append(lambda _: action())
        event.fire(Priority.of(klass, node), self.sim.delay_until(t, node))

    def _next_slot(self, i: int, k: int) -> None:
        s = slot_start(k, self.mac)
        if s <= self.sim.t_end + EPS_T:
            self._at(s, i, lambda: self._slot_begins(i, k))

    def _slot_begins(self, i: int, k: int) -> None:
        node = self._nodes[i]
        node.slot, node.burst_over = k, False
        self._next_slot(i, next_owned_slot(i + 1, slot_start(k + 1, self.mac), self.mac))
        self._try_send(i)

    def _kick(self, i: int) -> None:
        """``anytime``: an opportunity now, after the instant's deliveries, triggers, ticks."""
        node = self._nodes[i]
        if not node.kicked:
            node.kicked = True

            def kicked() -> None:
                node.kicked = False
                self._try_send(i)

            self._at(self.env.now, i, kicked)

    def _try_send(self, i: int) -> None:
        """An opportunity of node `i` now: its head goes on the air if it fits the window."""
        node, mac, now = self._nodes[i], self.mac, self.env.now
        k = node.slot
        if node.on_air is not None or k is None or node.burst_over:
            return
        if now > window_end(k, mac) + EPS_T:
            return  # an `anytime` message ready after the window: it waits for the next slot
        head, expired = node.queue.head(now)
        self._log(expired)
        if head is None:
            return
        if not fits(now, self._air(head.bits)[1], k, mac):
            node.burst_over = True  # no reordering: the head waits for the next slot
            return
        node.queue.pop()
        self._transmit(i, head, now)

    def _tx_ends(self, i: int) -> None:
        node = self._nodes[i]
        msg, t_tx, end = node.on_air
        node.on_air = None
        self.sim.trace.sender("tx_end", end, msg, t_tx=t_tx)
        if isinstance(self.mac, RANDOM_ACCESS):
            self._ready(i)
        else:
            self._try_send(i)  # a burst: the next head, if it fits the rest of the window

    # --- the MAC: random access -----------------------------------------------------------

    def _ready(self, i: int) -> None:
        """Node `i` may hold a ready message now (spec 07 §5.1): schedule its first attempt,
        after the jitter (drawn now), at the next slot boundary (slotted ALOHA) or now."""
        node, mac, now = self._nodes[i], self.mac, self.env.now
        if node.pending or node.on_air is not None or not len(node.queue):
            return
        node.pending = True
        if isinstance(mac, SlottedAlohaSpec):
            self._at(next_boundary(now, mac), i, lambda: self._attempt(i))
            return
        t = now + mac.jitter * self._rng[i].uniform() if mac.jitter > 0.0 else now
        self._at(t, i, lambda: self._attempt(i))

    def _attempt(self, i: int) -> None:
        """An attempt of node `i`'s head now: sent at once (ALOHA), or after a carrier sense
        (CSMA, spec 07 §5.5)."""
        node, mac, now = self._nodes[i], self.mac, self.env.now
        head, expired = node.queue.head(now)
        self._log(expired)
        if head is None:
            node.pending, node.attempts = False, 0
            return
        if not isinstance(mac, CsmaSpec):
            self._send_head(i, head)
            return
        if self.busy(i, now):
            node.attempts += 1
            if mac.max_attempts is not None and node.attempts >= mac.max_attempts:
                node.queue.pop()
                self.sim.trace.sender(
                    "mac_drop", now, head.message[0], reason="busy", queue=len(node.queue)
                )
                node.pending, node.attempts = False, 0
                self._ready(i)
                return
            if mac.persistence == "non_persistent":
                wait = backoff_wait(node.attempts, self._rng[i].uniform(), mac.backoff)
                self.sim.trace.sender(
                    "backoff", now, head.message[0], reason=f"{wait:.9g}", queue=len(node.queue)
                )
                self._at(now + wait, i, lambda: self._attempt(i))
            else:
                self._at(self.idle_instant(i, now), i, lambda: self._attempt(i))
            return
        if mac.persistence == "p_persistent" and mac.p < 1.0 and self._rng[i].uniform() >= mac.p:
            self._at(now + mac.slot, i, lambda: self._attempt(i))
            return
        self._send_head(i, head)

    def _send_head(self, i: int, head: Queued) -> None:
        node = self._nodes[i]
        node.pending, node.attempts = False, 0
        node.queue.pop()
        self._transmit(i, head, self.env.now)

    # --- the medium -------------------------------------------------------------------------

    def _transmit(self, i: int, item: Queued, t: float) -> None:
        """Put `item` on the air now: the rows, the signal at every node that hears it."""
        msg, logical = item.message
        spec = self.declared.get(msg.kind)
        if self.spec.queue.refresh == "transmit" and spec is not None and spec.refresh:
            msg = self.sim.agents[i].refresh(msg, t)  # the content and stamp of now
        node = self._nodes[i]
        w, t_air = self._air(item.bits)
        end = t + t_air
        self._longest = max(self._longest, t_air)
        node.on_air = (msg, t, end)
        node.tx.append((t, end))
        if len(node.tx) > 32:
            self._prune(node)
        trace = self.sim.trace
        trace.sender("tx_start", t, msg, t_tx=t, queue=len(node.queue))
        receivers = set(logical)
        here = self._position(i, t) if self._needs_positions else None
        range_max, acoustic = self.phy.range_max, self.phy.acoustic
        channel = self.sim.channel
        for j in self._ids:
            if j == i:
                continue
            d = 0.0
            if here is not None:
                d = float(np.linalg.norm(here - self._position(j, t)))
            logical_j = j in receivers
            if range_max is not None and d > range_max:
                if logical_j:
                    trace.drop(Drop(msg, j, "range", t=t, t_tx=t))
                continue
            lost = channel.lost(i, j, t, d, w) if logical_j else None
            a = t + channel.delay(i, j, t, d)
            level = received_level(d, acoustic) if acoustic is not None else None
            rec = _Reception(msg, j, t, a, a + t_air, logical_j, level)
            target = self._nodes[j]
            target.rx.append(rec)
            if len(target.rx) > 32:
                self._prune(target)
            if lost is not None:
                trace.drop(Drop(msg, j, lost, t=t, t_tx=t, t_rx_end=rec.b))
            elif logical_j:
                self._awaiting[id(rec)] = rec
                self._at(rec.b, j, lambda r=rec: self._decide(r), Priority.DELIVERY)
            else:
                self._overheard.setdefault(j, []).append((rec.a, rec.b))
        self._at(end, i, lambda: self._tx_ends(i))

    def _position(self, j: int, t: float) -> np.ndarray:
        agent = self.sim.agents[j]
        p = agent.behaviour.position(agent.state_at(t))
        if p is None:
            raise SchedulingError(
                f"the network needs the position of agent {j + 1} at t={t!r} s, found none"
            )
        return np.asarray(p, dtype=float)

    def _decide(self, rec: _Reception) -> None:
        """The end ``b`` of a logical reception: half duplex, collision, or a delivery."""
        node = self._nodes[rec.dst]
        a, b = rec.a, rec.b
        reason = None
        if any(s < b - EPS_T and a < e - EPS_T for s, e in node.tx):
            reason = "half_duplex"
        else:
            # NOTE: one sender's receptions never collide with each other: it sends one at a
            # time, and their overlap at a receiver (a burst's packets back to back) comes only
            # from the delay drawn anew at each start while the nodes move (M3 is between senders).
            src = rec.msg.src
            others = [
                r
                for r in node.rx
                if r is not rec and r.msg.src != src and r.a < b - EPS_T and a < r.b - EPS_T
            ]
            if others and not self._captured(rec, others):
                reason = "collision"
        if reason is not None:
            del self._awaiting[id(rec)]
            self.sim.trace.drop(Drop(rec.msg, rec.dst, reason, t=b, t_tx=rec.t_tx, t_rx_end=b))
            return
        decode = self.phy.decode_time
        delivery = Delivery(rec.msg, rec.dst, b + decode, t_tx=rec.t_tx, t_rx_end=b)
        agent = self.sim.agents[rec.dst]

        def delivered() -> None:
            del self._awaiting[id(rec)]  # it has its row now; a decode past the horizon none
            agent.receive(delivery)

        if decode == 0.0:
            delivered()
        else:
            self._at(delivery.t_recv, rec.dst, delivered, Priority.DELIVERY)

    def _captured(self, rec: _Reception, others: list[_Reception]) -> bool:
        """M4: whether `rec` survives its overlaps, its SIR at least ``phy.capture`` dB."""
        capture = self.phy.capture
        if capture is None or rec.level is None:
            return False
        return sir_db(rec.level, [r.level for r in others]) >= capture

    def _prune(self, node: _Node) -> None:
        """Forget signals and transmissions that no decision or sense can reach any more: an
        interval overlaps a later reception only if it ends after now - the longest airtime."""
        cutoff = self.env.now - self._longest - EPS_T
        node.rx = [r for r in node.rx if r.b > cutoff or id(r) in self._awaiting]
        node.tx = [(s, e) for s, e in node.tx if e > cutoff]

    # --- carrier sense (M5) -----------------------------------------------------------------

    def busy(self, node: int, t: float) -> bool:
        """Whether `node` senses the channel busy at `t` (spec 07 M5): it transmits, or a
        signal is arriving at it, ``a <= t < b``.

        Parameters
        ----------
        node : int
            The node, 0-based.
        t : float
            The instant of the sense, now or later, in s.
        """
        return bool(self._busy_until(node, t))

    def idle_instant(self, node: int, t: float) -> float:
        """The idle instant after a sense at `t` (spec 07 M5): the latest end of the signals
        (and of its own transmission) that make `node` busy at `t`; `t` itself when idle.
        The caller senses again then: new signals may have arrived meanwhile.

        Parameters
        ----------
        node : int
            The node, 0-based.
        t : float
            The instant of the sense, now or later, in s.
        """
        return max(self._busy_until(node, t), default=t)

    def _busy_until(self, node: int, t: float) -> list[float]:
        n = self._nodes[node]
        ends = [r.b for r in n.rx if r.a <= t + EPS_T and t < r.b - EPS_T]
        if n.on_air is not None and n.on_air[1] <= t + EPS_T and t < n.on_air[2] - EPS_T:
            ends.append(n.on_air[2])
        return ends

    # --- the end of the run -----------------------------------------------------------------

    def unrecorded(self) -> dict[int, list[tuple[float, float]]]:
        """Reception intervals with no row, by 1-based node: overheard by a node that is no
        logical receiver, or still arriving (or decoding) at the horizon (spec 07 §10.1)."""
        out = {j + 1: list(spans) for j, spans in self._overheard.items()}
        for rec in self._awaiting.values():
            out.setdefault(rec.dst + 1, []).append((rec.a, rec.b))
        return out

    def declared_bits(self) -> dict[str, int]:
        """``B`` of every declared kind (and every kind of ``channel.sizes``)."""
        return _kind_bits(self.spec, self.declared)

    def summary(self, events: pa.Table) -> dict:
        """The ``network`` block of ``summary.json`` (spec 07 §10.1) of this run.

        Parameters
        ----------
        events : pyarrow.Table
            The run's event rows (`etcsim.engine.trace.Trace.events_table`).
        """
        spec = self.spec
        return network_summary(
            events,
            self.sim.t_end,
            self._n_agents,
            spec.mac,
            spec.phy,
            spec.energy,
            kinds=self.declared_bits(),
            delay_bound=network_report(spec, self.declared, self._senders)["delay_bound"],
            extra_receptions=self.unrecorded(),
        )
