"""`HybridAgent`: the simpy process that drives one behaviour between discontinuities.

The loop (design §3): restart at the current instant, propagate the local state to the first
trigger crossing, the next tick, the next sampling instant or the look-ahead cap, then wait
until that instant or an earlier arrival; evaluate the dense segment at the wake-up time and
restart there.

Same-instant order, imposed by the engine through simpy event priorities (simpy alone orders
ties by scheduling order): topology changes, then deliveries, then the agents' own triggers,
then ticks, then late ticks, then the network's MAC actions (a run with ``channel.mac``, spec
07 M7: a message enqueued by any hook at an instant can go on the air at that instant), then
plain re-plans; within each class, by agent id. At every
restart the agent applies, in this order, the deliveries that have arrived (by arrival order),
then every trigger whose function is already ``>= -trigger_tol`` times its threshold's size at
the instant (a crossing detector misses one satisfied at the segment start, spec 02 §4.6;
relative, so that the units of a model change no event), then a due tick, re-testing the
triggers after each reset. A late tick runs only when the agent wakes in the late-tick class,
so after every delivery and every tick of its instant (behaviour rule 10).

The receiver's stale policy ``apply_newest`` keeps the newest sequence number per sender and
message kind: a newer message of one kind never makes an older one of another kind stale.

Planning a nonlinear segment waits for the instant's other events (a wake-up of its own at
re-plan priority), so that a same-instant delivery does not discard an integration just made;
the restarts and their states are the same either way.

The agent keeps exactly one pending wake-up event (its *gate*) and never a pending store ``get``,
so no request can swallow a message (style C11). A planned wake-up that an arrival overtook
stays in simpy's heap until it falls due and is then ignored; such stale alarms are counted.
"""

from __future__ import annotations

import dataclasses
import math
from collections import deque

import numpy as np
import simpy

from etcsim.engine.behaviour import Behaviour, Reset, TickGrid
from etcsim.engine.channel import Delivery, Message
from etcsim.engine.integrate import OdePropagator, Segment, SolverStats, SwitchedPropagator
from etcsim.engine.settings import SolverSpec
from etcsim.engine.zeno import projected_firings
from etcsim.errors import SchedulingError, SolverError, ZenoError

__all__ = ["TRIGGER_TOL_FLOOR", "HybridAgent", "Priority", "Wake"]

TRIGGER_TOL_FLOOR = 1e-300
"""The least restart tolerance of a trigger, far below any physical scale (a threshold of 0)."""

_GRID_PROBE = 1e-6
"""`HybridAgent.on_grid` looks for the agent's instants from this long before, s: beyond the
tick grids' own tolerance (`TickGrid.tol`), below any tick spacing."""


class Priority:
    """Classes of same-instant events, lowest first; `of` adds the agent id as tie-break."""

    TOPOLOGY, DELIVERY, TRIGGER, TICK, LATE_TICK, NETWORK, REPLAN, END = range(1, 9)
    _SPAN = 1 << 24

    @classmethod
    def of(cls, klass: int, agent: int) -> int:
        """simpy priority of class `klass` for `agent` (0-based)."""
        return klass * cls._SPAN + agent


class Wake(simpy.Event):
    """An event the engine schedules itself at a chosen priority.

    NOTE: simpy's `Timeout` is built the same way (set ``_ok``/``_value``, then
    ``env.schedule``); the public ``succeed`` always uses priority NORMAL, which would let
    simpy's insertion order, not the engine, decide same-instant ties.
    """

    def fire(self, priority: int, delay: float = 0.0, value=None) -> None:
        """Schedule this event `delay` seconds from now with `priority`."""
        self._ok = True
        self._value = value
        self.env.schedule(self, priority, delay)


def propagator_for(behaviour: Behaviour, solver: SolverSpec) -> SwitchedPropagator:
    """The propagator of `behaviour`'s segments, chosen once from the settings: its compiled
    right-hand side where it offers one and ``solver`` asks for compiled RK45 (behaviour rule
    14), else its ``derivative`` under ``solver.method``; exact LTI segments where ``lti()``
    gives dynamics."""
    tolerances = {
        "rtol": solver.rtol,
        "atol": solver.atol,
        "max_step": solver.max_step or math.inf,
    }
    compiled = getattr(behaviour, "compiled", None)
    if solver.compiled and solver.method == "RK45" and compiled and compiled() is not None:
        # numba loads with the first compiled propagator (imports only where used).
        from etcsim.engine.compiled import CompiledPropagator

        nonlinear = CompiledPropagator(compiled, **tolerances)
    else:
        nonlinear = OdePropagator(behaviour.derivative, method=solver.method, **tolerances)
    return SwitchedPropagator(behaviour.lti, solver.lti_scan_step, nonlinear)


@dataclasses.dataclass(frozen=True)
class _Refreshed:
    """The state after a refresh at transmission (`HybridAgent.refresh`), applied at the
    agent's restart of that instant."""

    z: np.ndarray


class HybridAgent:
    """Runs one `Behaviour` as a simpy process; see the module docstring for the loop.

    Parameters
    ----------
    sim : Simulation
        The owning simulation (clock, channel, trace, settings).
    behaviour : Behaviour
        The passive mechanism object.

    Attributes
    ----------
    stats : SolverStats
        What the agent's segments cost: every segment's at its planning, each refinement's
        when it runs.
    """

    def __init__(self, sim, behaviour: Behaviour) -> None:
        self.sim = sim
        self.behaviour = behaviour
        self.index = behaviour.agent
        self.inbox: list = []
        self.finished = False
        self._gate: Wake | None = None
        self._alarm: Wake | None = None
        self._alarm_priority = 0
        self._alarm_klass = Priority.REPLAN
        self._seg: Segment | None = None
        self._z = np.array(behaviour.z0, dtype=float)
        self._last_seq: dict[tuple[int, str], int] = {}
        self._fired: dict[int, tuple[float, int]] = {}
        self._bursts: dict[int, deque] = {}
        self._checked: dict[int, int] = {}
        triggers = behaviour.triggers
        self._exact = [k for k, tr in enumerate(triggers) if tr.mode == "exact"]
        self._quiet_below = {k: self._quiet_bound(k) for k in self._exact}
        self._sampled = [k for k, tr in enumerate(triggers) if tr.mode == "sampled"]
        t0 = sim.env.now
        self._sample_grid = {k: TickGrid(triggers[k].period) for k in self._sampled}
        self._next_sample = {k: grid.next(t0) for k, grid in self._sample_grid.items()}
        self._next_tick = behaviour.next_tick(t0)
        self._late: TickGrid | None = getattr(behaviour, "late_ticks", None)
        self._next_late = self._late.first(t0) if self._late is not None else math.inf
        self._observe = getattr(behaviour, "observe", None)
        self._sample_estimates = getattr(behaviour, "sample_estimates", None)
        self._propagator = propagator_for(behaviour, sim.solver)
        self.stats = SolverStats()

    # --- called by the simulation ---------------------------------------------------------

    def start(self) -> None:
        """Behaviour rule 9: the optional start hook, before any agent plans."""
        on_start = getattr(self.behaviour, "on_start", None)
        if on_start is not None:
            t0 = self.sim.env.now
            self._z = self._apply(t0, on_start(t0, self._z.copy()), "start")

    def state_at(self, t: float) -> np.ndarray:
        """The local state at `t` (within the current segment)."""
        return self._seg(t) if self._seg is not None and t > self._seg.t0 else self._z

    def refresh(self, msg: Message, t: float) -> Message:
        """`msg` of this agent goes on the air now (``channel.queue.refresh: transmit``, spec
        07 Decisions 2): the behaviour's ``refresh(t, z, kind)`` gives the content of now and
        the state after it (the replica reset, as at a trigger), which the agent restarts
        from at this instant. Returns the message sent: stamped now, its payload the fresh
        one; `msg` itself when the behaviour has no such hook or returns None."""
        hook = getattr(self.behaviour, "refresh", None)
        if hook is None or self.finished:
            return msg
        reset = hook(t, self.state_at(t).copy(), msg.kind)
        if reset is None:
            return msg
        if reset.record:
            self.sim.trace.record(self.index, t, "refresh", reset.record)
        self.inbox.append(_Refreshed(np.asarray(reset.z, dtype=float)))
        self._wake(Priority.NETWORK)
        payload = np.array(reset.outbox[0].payload, dtype=float)
        payload.flags.writeable = False
        return dataclasses.replace(msg, t_sent=float(t), payload=payload)

    def receive(self, delivery: Delivery) -> None:
        """A message arrives now: queue it and wake the agent at delivery priority."""
        self.sim.trace.deliver(delivery)
        if not self.finished:
            self.inbox.append(delivery)
            self._wake(Priority.DELIVERY)

    def notify_topology(self, adjacency: np.ndarray) -> None:
        """The topology changes now: queue the new adjacency and wake the agent."""
        if not self.finished:
            self.inbox.append(adjacency)
            self._wake(Priority.TOPOLOGY)

    def _wake(self, klass: int) -> None:
        if self._gate is not None and not self._gate.triggered:
            self._gate.fire(Priority.of(klass, self.index), value=None)

    def _on_alarm(self, event: Wake) -> None:
        if event is not self._alarm:
            self.sim.trace.counters["stale_alarms"] += 1
        elif not self._gate.triggered:
            self._gate.fire(self._alarm_priority, value=event.value)

    # --- the process ------------------------------------------------------------------------

    def run(self):
        """The simpy process generator."""
        env, sim = self.sim.env, self.sim
        t, z, forced, late = env.now, self._z, None, False
        while True:
            z = self._restart(t, z, forced, late)
            self._z, self._seg = z, None
            if t >= sim.t_end - sim.solver.time_tol:
                # Within the time tolerance of the horizon is the horizon: every agent's last
                # signal row is at t_end, whatever the rounding of its last event.
                self._record_point(sim.t_end, z)
                self.finished = True
                return
            if self._deferrable(t):
                # Integrate only once the instant's other events are done: a delivery that
                # arrives meanwhile restarts here, with nothing integrated in vain.
                self._gate = Wake(env)
                self._arm(t, Priority.REPLAN)
                if (yield self._gate) is None:
                    t, forced, late = env.now, None, False
                    continue
            seg, klass = self._plan(t, z)
            self._seg = seg
            self._gate = Wake(env)
            self._arm(seg.t1, klass)
            planned = yield self._gate
            while planned is not None and seg.needs_refine:
                # Reached a suspect window undisturbed: resolve it now.
                self.stats += seg.refine()
                self._gate = Wake(env)
                self._arm(seg.t1, self._klass(seg))
                planned = yield self._gate
            t_new = planned if planned is not None else env.now
            forced = None
            if planned is not None and seg.which is not None:
                forced = self._exact[seg.which]
            late = planned is not None and self._alarm_klass == Priority.LATE_TICK
            if seg.checks:
                self._check_invariant(seg, t_new)
            if self._observe is not None:
                self._observe(seg, t, t_new)
            self._record_segment(seg, t, t_new)
            z = seg(t_new) if t_new > t else z
            t = t_new

    def _arm(self, t_wake: float, klass: int) -> None:
        alarm = Wake(self.sim.env)
        alarm.callbacks.append(self._on_alarm)
        self._alarm = alarm
        self._alarm_klass = klass
        self._alarm_priority = Priority.of(klass, self.index)
        alarm.fire(self._alarm_priority, self.sim.delay_until(t_wake, self.index), value=t_wake)

    def on_grid(self, t: float) -> float:
        """`t`, or the agent's own instant (a tick, a sampling instant, a late tick) within
        ``solver.time_tol`` of it.

        An arrival due at a tick up to rounding (sent at 0.05 with a 0.01 s delay it is due at
        0.060000000000000005) is at the tick, so the documented order of one instant,
        deliveries before ticks, holds whatever the rounding of the sum.
        """
        if self._next_tick == math.inf and not self._sample_grid and self._late is None:
            return t  # no instants of its own (its ticks change only at its own restarts)
        tol = self.sim.solver.time_tol
        probe = t - _GRID_PROBE
        nexts = [self.behaviour.next_tick, *(g.next for g in self._sample_grid.values())]
        if self._late is not None:
            nexts.append(self._late.next)
        for following in nexts:
            instant = following(probe)
            while instant < t - tol:
                later = following(instant)
                if not later > instant:
                    break  # a next_tick that does not move on: no instant of it near t
                instant = later
            if t - tol <= instant <= t + tol:
                return instant
        return t

    def _deferrable(self, t: float) -> bool:
        """Whether planning at `t` may wait for the instant's remaining events: a nonlinear
        segment (costly to integrate) with nothing of this agent's own due at `t`."""
        if self.behaviour.lti() is not None:
            return False
        return self._next_own() > t + self.sim.solver.time_tol

    def _next_own(self) -> float:
        """The agent's next own instant: a tick, a sampled trigger check or a late tick."""
        t_sample = min(self._next_sample.values(), default=math.inf)
        return min(self._next_tick, t_sample, self._next_late)

    def _plan(self, t: float, z: np.ndarray) -> tuple[Segment, int]:
        sim, b = self.sim, self.behaviour
        t_stop = min(sim.t_end, t + sim.solver.lookahead, self._next_own())
        exact = [b.triggers[k] for k in self._exact]
        try:
            seg = self._propagator.propagate(t, z, t_stop, exact)
        except SolverError as exc:
            raise exc.for_agent(self.index + 1) from None
        self.stats += seg.stats
        return seg, self._klass(seg)

    def _klass(self, seg: Segment) -> int:
        """Priority class of the wake-up at the end of `seg`."""
        if seg.needs_refine:
            return Priority.REPLAN
        if seg.which is not None:
            return Priority.TRIGGER
        if seg.t1 in (self._next_tick, min(self._next_sample.values(), default=math.inf)):
            return Priority.TICK
        if seg.t1 == self._next_late:
            return Priority.LATE_TICK
        return Priority.REPLAN

    def _check_invariant(self, seg: Segment, t_new: float) -> None:
        """Record the invariant violations of the span of `seg` the agent lived through."""
        for v in seg.violations_before(t_new, self.sim.solver.invariant_tol):
            name = self.behaviour.triggers[self._exact[v.trigger]].name
            self.sim.trace.violation(self.index, v.t, name, v.excess)

    # --- restart: deliveries, triggers, ticks at one instant --------------------------------

    def _restart(self, t: float, z: np.ndarray, forced: int | None, late: bool) -> np.ndarray:
        b, tol = self.behaviour, self.sim.solver.time_tol
        for item in self.inbox:
            if isinstance(item, Delivery):
                if not self._accept(item):
                    continue
                z = self._apply(t, b.on_message(t, z, item.msg), "message")
            elif isinstance(item, _Refreshed):
                z = item.z
            else:
                z = self._apply(t, b.on_topology(t, z, item), "topology")
        self.inbox.clear()
        due = [k for k in self._sampled if self._next_sample[k] <= t + tol]
        for k in due:
            self._next_sample[k] = self._sample_grid[k].next(t)
        while True:
            z, forced, due = self._fire_triggers(t, z, forced, due)
            if self._next_tick <= t + tol:
                self._next_tick = b.next_tick(t)
                if not self._next_tick > t:
                    raise SchedulingError(
                        f"agent {self.index + 1}: next tick at t={self._next_tick!r} s "
                        f"is not after now={t!r} s"
                    )
                z = self._apply(t, b.on_tick(t, z), "tick")
                continue
            if late:
                late, self._next_late = False, self._late.next(t)
                z = self._apply(t, b.on_late_tick(t, z), "late_tick")
                continue
            return z

    def _fire_triggers(self, t, z, forced, due):
        b = self.behaviour
        while True:
            fire = None
            if forced is not None:
                fire, forced = forced, None
            else:
                for k in self._exact:
                    g = float(b.triggers[k].g(t, z))
                    if g >= 0.0 or (g >= -self._quiet_below[k] and g >= -self._restart_tol(k, t)):
                        fire = k
                        break
                else:
                    for k in due:
                        if float(b.triggers[k].g(t, z)) >= 0.0:
                            fire = k
                            due = [d for d in due if d != k]
                            break
            if fire is None:
                return z, None, []
            self._count_firing(t, z, fire)
            z = self._apply(t, b.on_trigger(t, z, b.triggers[fire].name), "trigger")

    def _quiet_bound(self, k: int) -> float:
        """A restart tolerance no instant of exact trigger `k` exceeds: trigger_tol times its
        threshold's ``upper`` bound where it has one (a value further below zero is quiet
        without evaluating the threshold), else infinity."""
        scale = self.behaviour.triggers[k].scale
        upper = 1.0 if scale is None else getattr(scale, "upper", None)
        if upper is None:
            return math.inf
        return max(self.sim.solver.trigger_tol * abs(float(upper)), TRIGGER_TOL_FLOOR)

    def _restart_tol(self, k: int, t: float) -> float:
        """How far below zero exact trigger `k` may be at a restart instant and fire: the
        relative ``solver.trigger_tol`` of its threshold's size at `t` (1 without a scale),
        never below `TRIGGER_TOL_FLOOR`, so that scaling a model's units scales nothing else."""
        scale = self.behaviour.triggers[k].scale
        size = 1.0 if scale is None else float(np.max(np.abs(scale(t))))
        return max(self.sim.solver.trigger_tol * size, TRIGGER_TOL_FLOOR)

    def _count_firing(self, t: float, z: np.ndarray, k: int) -> None:
        """Zeno guards: refires at one instant, firings accumulating in a short window, and a
        firing rate that, projected to the horizon with the threshold's decay
        (`etcsim.engine.zeno.projected_firings`), exceeds ``solver.max_ticks`` firings."""
        solver = self.sim.solver
        t_last, count = self._fired.get(k, (-math.inf, 0))
        count = count + 1 if t - t_last <= solver.zeno_window else 1
        self._fired[k] = (t, count)
        trig = self.behaviour.triggers[k]
        if count > solver.zeno_max_refires:
            raise ZenoError(self.index + 1, t, trig.name, float(trig.g(t, z)), count)
        if trig.mode != "exact":
            return  # a sampled trigger fires at most once per check: periodic, not Zeno
        recent = self._bursts.setdefault(k, deque(maxlen=solver.zeno_burst))
        recent.append(t)
        if len(recent) < solver.zeno_burst:
            return
        span = t - recent[0]
        if span <= solver.zeno_burst_window:
            value = float(trig.g(t, z))
            raise ZenoError(self.index + 1, t, trig.name, value, len(recent), span)
        self._checked[k] = checked = self._checked.get(k, 0) + 1
        if checked % solver.zeno_burst == 0:  # once per burst of firings: the projection's cost
            projected = projected_firings((len(recent) - 1) / span, t, self.sim.t_end, trig.scale)
            if projected > solver.max_ticks:
                value = float(trig.g(t, z))
                raise ZenoError(self.index + 1, t, trig.name, value, len(recent), span, projected)

    def _accept(self, delivery: Delivery) -> bool:
        msg = delivery.msg
        key = (msg.src, msg.kind)
        last = self._last_seq.get(key, 0)
        if self.sim.channel.spec.policy == "apply_newest" and msg.seq <= last:
            self.sim.trace.stale(delivery)
            return False
        self._last_seq[key] = max(last, msg.seq)
        return True

    def _apply(self, t: float, reset: Reset, hook: str) -> np.ndarray:
        if reset.record:
            self.sim.trace.record(self.index, t, hook, reset.record)
        for out in reset.outbox:
            self.sim.broadcast(self.index, t, out)
        return np.asarray(reset.z, dtype=float)

    # --- signals on the output grid ----------------------------------------------------------

    def _record_segment(self, seg: Segment, t_a: float, t_b: float) -> None:
        dt = self.sim.output_dt
        k_lo = math.ceil(t_a / dt - 1e-9)
        k_hi = math.ceil(t_b / dt - 1e-9)
        if k_hi > k_lo:
            times = np.arange(k_lo, k_hi) * dt
            self._emit(times, seg(times))

    def _record_point(self, t: float, z: np.ndarray) -> None:
        self._emit(np.array([t]), z[:, None])

    def _emit(self, times: np.ndarray, states: np.ndarray) -> None:
        trace = self.sim.trace
        for agent, columns in self.behaviour.sample(times, states).items():
            trace.sample(agent, times, columns)
        if self._sample_estimates is not None:
            trace.estimate(self.index, times, self._sample_estimates(times, states))
