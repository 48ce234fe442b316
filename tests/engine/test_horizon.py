"""A horizon within the time tolerance of an event (a broadcast, a delivery, a tick) is the
horizon: the run completes, every agent's last signal row is at t_end, and the event's rows are
those of a longer run, once: all of them up to the horizon, and none that the longer run has
not."""

import numpy as np
import pyarrow.compute as pc
import pytest

from etcsim.runner import simulate
from tests.conftest import scenario

OFFSETS = [-4e-15, 0.0, 4e-15]


def rows_near(run, kind: str, t: float, horizon: float = np.inf) -> int:
    """Rows of `kind` within 1e-12 s of `t`, up to `horizon`."""
    events = run.events
    near = pc.less_equal(pc.abs(pc.subtract(events.column("t"), t)), 1e-12)
    near = pc.and_(near, pc.less_equal(events.column("t"), horizon))
    return len(events.filter(pc.and_(pc.equal(events.column("kind"), kind), near)))


def ends_at_the_horizon(run, horizon: float) -> bool:
    t = run.signals.column("t").to_numpy()
    agent = run.signals.column("agent").to_numpy()
    return all(t[agent == i].max() == horizon for i in np.unique(agent))


@pytest.fixture(scope="module")
def coordination():
    """Mission A's coordination over 20 s, its first triggered broadcast and the first
    delivery after it (2 s delays)."""
    run = simulate(scenario("cpf_delay_coordination", "horizon=20"))
    kinds = run.events.column("kind").to_pylist()
    times = run.events.column("t").to_pylist()
    sent = min(t for t, k in zip(times, kinds, strict=True) if k == "broadcast" and t > 0)
    received = min(t for t, k in zip(times, kinds, strict=True) if k == "deliver" and t > sent)
    return run, {"broadcast": sent, "deliver": received}


@pytest.mark.parametrize("kind", ["broadcast", "deliver"])
@pytest.mark.parametrize("offset", OFFSETS)
def test_a_horizon_at_an_event(coordination, kind, offset):
    """The repro of 8.177674105421914 s: a crossing a few ulp before the horizon."""
    long, instants = coordination
    horizon = instants[kind] + offset
    run = simulate(scenario("cpf_delay_coordination", f"horizon={horizon!r}"))
    assert ends_at_the_horizon(run, horizon)
    # The longer run's rows up to the horizon, and at most those within the time tolerance of
    # it (two agents' twin events an ulp apart; a trigger within trigger_tol at t_end fires).
    found = rows_near(run, kind, instants[kind])
    assert rows_near(long, kind, instants[kind], horizon) <= found
    assert found <= rows_near(long, kind, instants[kind])
    assert found > 0 or offset < 0


@pytest.mark.parametrize("offset", OFFSETS)
def test_a_horizon_at_a_tick(offset):
    """Periodic broadcasts every 0.01 s: a horizon at the 5th tick, 0.05 s, give or take."""
    horizon = 0.05 + offset
    run = simulate(scenario("consensus_six_agents_periodic", f"horizon={horizon!r}"))
    assert ends_at_the_horizon(run, horizon)
    assert rows_near(run, "broadcast", 0.05) in ((0, 6) if offset < 0 else (6,))
