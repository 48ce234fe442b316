"""Engine additions for the estimation chapters: start hook, stale policy per kind, tick grids and
late ticks, per-event records, addressed messages, sensor streams, max_step, behaviour rules."""

import math

import numpy as np
import pytest

from etcsim.engine import (
    ChannelSpec,
    LtiDynamics,
    Outgoing,
    Reset,
    SeedTree,
    Topology,
    propagate_ode,
)
from etcsim.engine.behaviour import TickGrid
from etcsim.engine.channel import UniformDelay
from etcsim.errors import SchedulingError
from tests.conftest import run_behaviours

STAR = Topology.from_edges([[1, 2], [1, 3], [2, 1], [3, 1]], directed=True)


class Scripted:
    """x' = rate; logs every hook as (t, hook, detail). Ticks on `ticks`, late ticks on `late`.

    `outbox(t, hook)` returns the messages a hook sends; `record(t, hook)` its record.
    """

    def __init__(self, agent, *, ticks=None, late=None, start=False, outbox=None, record=None):
        self.agent = agent
        self.z0 = np.zeros(1)
        self.rate = 1.0
        self.triggers = ()
        self.ticks = ticks
        self.late_ticks = late
        self.log: list[tuple[float, str, object]] = []
        self._outbox = outbox or (lambda t, hook: ())
        self._record = record or (lambda t, hook: None)
        if start:
            self.on_start = self._on_start

    def lti(self):
        return LtiDynamics(np.zeros((1, 1)), np.array([self.rate]))

    def derivative(self, t, z):
        return np.array([self.rate])

    def next_tick(self, after):
        return self.ticks.next(after) if self.ticks is not None else math.inf

    def _reset(self, t, z, hook, detail=None):
        self.log.append((t, hook, detail))
        return Reset(z, tuple(self._outbox(t, hook)), self._record(t, hook))

    def _on_start(self, t, z):
        return self._reset(t, z, "start")

    def on_tick(self, t, z):
        return self._reset(t, z, "tick")

    def on_late_tick(self, t, z):
        return self._reset(t, z, "late_tick")

    def on_trigger(self, t, z, name):
        return self._reset(t, z, "trigger")

    def on_message(self, t, z, msg):
        return self._reset(t, z, "message", (msg.src, msg.kind, msg.seq))

    def on_topology(self, t, z, adjacency):
        return Reset(z)

    def sample(self, t, z):
        return {self.agent: {"x": z[0], "rate": np.full(np.shape(t), self.rate)}}

    def position(self, z):
        return None


def _hello(t, hook):
    return [Outgoing("hello", np.array([t]), 8)] if hook == "start" else []


def test_start_hook_broadcasts_at_t0_before_any_plan():
    """Rule 9: every start hook runs at t0 in agent order; its broadcasts go out at t0, are
    counted as broadcasts and, with no delay, are delivered at t0."""
    agents = [Scripted(i, start=True, outbox=_hello) for i in range(3)]
    sim = run_behaviours(agents, STAR, ChannelSpec(), t_end=0.2)
    events = sim.trace.events_table().to_pydict()
    sent = [(t, a) for t, k, a in zip(events["t"], events["kind"], events["agent"], strict=True)]
    assert [a for t, a in sent if t == 0.0][:3] == [1, 2, 3]
    assert events["kind"].count("broadcast") == 3 and events["kind"].count("deliver") == 4
    assert [entry[:2] for entry in agents[0].log] == [(0.0, "start"), (0.0, "message")] + [
        (0.0, "message")
    ]


def test_stale_policy_keeps_the_newest_per_sender_and_kind():
    """Two kinds per tick over a 0-0.1 s uniform link, ticks 0.5 s apart: no message of a kind
    is ever overtaken by one of its own kind, so every one of them must be applied, even when
    the other kind, sent just after, arrives first."""
    overtaken = 0
    for seed in range(20):

        def two_kinds(t, hook):
            if hook != "tick":
                return []
            return [Outgoing("a", np.array([t]), 8), Outgoing("b", np.array([t]), 8)]

        sender = Scripted(0, ticks=TickGrid(0.5), outbox=two_kinds)
        receiver = Scripted(1)
        pair = Topology.from_edges([[1, 2]], directed=True)
        spec = ChannelSpec(delay=UniformDelay(low=0.0, high=0.1))
        sim = run_behaviours([sender, receiver], pair, spec, t_end=5.0, seed=seed)
        applied = [d for _, hook, d in receiver.log if hook == "message"]
        assert len(applied) == 2 * 9, f"seed {seed}: {len(applied)} of 18 applied"
        assert "stale" not in sim.trace.events_table().column("kind").to_pylist()
        order = [kind for _, kind, _ in applied]
        overtaken += sum(order[k : k + 2] == ["b", "a"] for k in range(0, len(order), 2))
    assert overtaken > 20  # the case the per-sender policy got wrong really happens


def test_tick_grid_has_an_absolute_tolerance_and_an_offset():
    """TickGrid(period, offset, tol): contains and next, the first instant being the offset."""
    grid = TickGrid(2.0)
    assert not grid.contains(2.000001) and grid.contains(2.0 + 1e-10)
    assert grid.next(0.0) == 2.0 and grid.next(2.0 - 1e-12) == 4.0 and grid.first(0.0) == 0.0
    shifted = TickGrid(2.0, offset=0.5)
    assert shifted.first(0.0) == 0.5 and shifted.next(0.0) == 0.5 and shifted.next(0.5) == 2.5
    assert not shifted.contains(0.0) and shifted.contains(4.5)
    fine = TickGrid(0.1)
    t = 0.0
    for k in range(1, 10001):
        t = fine.next(t)
        assert t == k * 0.1  # k * period, no drift from summing
    once = TickGrid(math.inf, offset=3.0)
    assert once.first(0.0) == 3.0 and once.next(3.0) == math.inf


def test_late_ticks_run_after_every_delivery_and_tick_of_their_instant():
    """Rule 10: agent 1 fuses at t = 0, 0.5, 1.0 after what agents 2 and 3 sent at that
    instant (start hooks at t0, ticks later) was delivered, although it has the lowest id."""

    def report(t, hook):
        return [Outgoing(hook, np.array([t]), 8)] if hook in ("start", "tick") else []

    fusion = Scripted(0, late=TickGrid(0.5))
    trackers = [Scripted(i, start=True, ticks=TickGrid(0.5), outbox=report) for i in (1, 2)]
    run_behaviours([fusion, *trackers], STAR, ChannelSpec(), t_end=1.2)
    late = [t for t, hook, _ in fusion.log if hook == "late_tick"]
    assert late == [0.0, 0.5, 1.0]
    for t_k in late:
        at = [(hook, d) for t, hook, d in fusion.log if t == t_k]
        assert [hook for hook, _ in at] == ["message", "message", "late_tick"]
        assert {d[0] for hook, d in at if hook == "message"} == {1, 2}


def test_records_are_collected_per_event():
    """Reset.record: t, agent, hook and NaN-filled named columns; vectors become name_1..d."""

    def record(t, hook):
        if hook == "tick":
            return {"innovation": [t, -t], "k": 1.0}
        return {"k": 2.0} if hook == "late_tick" else None

    agent = Scripted(0, ticks=TickGrid(0.25), late=TickGrid(0.5, offset=0.1), record=record)
    sim = run_behaviours([agent], Topology(np.zeros((1, 1))), ChannelSpec(), t_end=0.8)
    table = sim.trace.records_table().to_pydict()
    assert table["hook"] == ["late_tick", "tick", "tick", "late_tick", "tick"]
    assert table["t"] == pytest.approx([0.1, 0.25, 0.5, 0.6, 0.75])
    assert table["agent"] == [1] * 5
    assert table["k"] == [2.0, 1.0, 1.0, 2.0, 1.0]
    assert table["innovation_2"][1:3] == [-0.25, -0.5] and math.isnan(table["innovation_1"][0])


def test_addressed_messages_reach_only_their_receivers():
    """Outgoing.to: one broadcast event, deliveries only to the addressed out-neighbours."""

    def plan(t, hook):
        return [Outgoing("plan", np.array([t]), 8, to=(2,))] if hook == "tick" else []

    agents = [Scripted(0, ticks=TickGrid(0.5), outbox=plan), Scripted(1), Scripted(2)]
    sim = run_behaviours(agents, STAR, ChannelSpec(), t_end=1.2)
    kinds = sim.trace.events_table().to_pydict()
    assert kinds["kind"].count("broadcast") == 2
    delivered = {a for k, a in zip(kinds["kind"], kinds["agent"], strict=True) if k == "deliver"}
    assert delivered == {3}
    assert not [e for e in agents[1].log if e[1] == "message"]


def test_an_address_that_is_not_an_out_neighbour_is_an_engine_error():
    def stray(t, hook):
        return [Outgoing("plan", np.array([t]), 8, to=(1,))] if hook == "tick" else []

    agents = [Scripted(0), Scripted(1, ticks=TickGrid(0.5), outbox=stray), Scripted(2)]
    with pytest.raises(SchedulingError, match=r"agent 2 addressed 'plan' at t=0.5 s to 2, not"):
        run_behaviours(agents, STAR, ChannelSpec(), t_end=1.0)


def test_sensor_streams_are_independent_and_reproducible():
    """One stream per agent and sensor; a new sensor never shifts another's draws."""
    a = SeedTree(7).sensor_rng(1, 0).normal(size=5)
    tree = SeedTree(7)
    tree.sensor_rng(1, 1).normal(size=100)
    np.testing.assert_array_equal(tree.sensor_rng(1, 0).normal(size=5), a)
    assert not np.allclose(SeedTree(7).sensor_rng(1, 1).normal(size=5), a)
    assert not np.allclose(SeedTree(7).sensor_rng(2, 0).normal(size=5), a)
    assert not np.allclose(SeedTree(7).agent_rng(1).normal(size=5), a)


@pytest.mark.parametrize("method", ["RK45", "LSODA"])
def test_max_step_bounds_every_solver_step(method):
    seg = propagate_ode(
        lambda t, z: -z,
        0.0,
        np.ones(1),
        1.0,
        [],
        rtol=1e-6,
        atol=1e-9,
        method=method,
        max_step=0.01,
    )
    assert np.diff(seg.evaluate.ts).max() <= 0.01 + 1e-15
    free = propagate_ode(lambda t, z: -z, 0.0, np.ones(1), 1.0, [], rtol=1e-6, atol=1e-9)
    assert np.diff(free.evaluate.ts).max() > 0.05


class Switching(Scripted):
    """Nonlinear path (no lti) whose rate, an attribute, changes only in on_tick."""

    def lti(self):
        return None

    def on_tick(self, t, z):
        self.rate = 3.0
        return super().on_tick(t, z)


def test_derivative_and_sample_read_attributes_set_in_hooks():
    """Rules 11-12: x' = rate with rate 1 -> 3 at the tick t = 0.5, so x(1) = 0.5 + 1.5; the
    sample at 0.4 shows the old rate, the grid instant 0.5 (an event) the new one."""
    agent = Switching(0, ticks=TickGrid(0.5))
    sim = run_behaviours([agent], Topology(np.zeros((1, 1))), ChannelSpec(), t_end=1.0)
    table = sim.trace.signals_table().to_pydict()
    x = dict(zip(np.round(table["t"], 9), table["x"], strict=True))
    rate = dict(zip(np.round(table["t"], 9), table["rate"], strict=True))
    assert x[1.0] == pytest.approx(2.0, abs=1e-9)
    assert rate[0.4] == 1.0 and rate[0.5] == 3.0
