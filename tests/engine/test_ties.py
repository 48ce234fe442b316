"""A delivery due at a tick up to rounding is at the tick: the documented order of one instant
(deliveries before ticks) holds for decimal periods as for the binary-exact 0.125 s."""

import numpy as np
import pytest

from etcsim.runner import simulate
from tests.conftest import scenario


def final_states(period: float, delay: float) -> np.ndarray:
    """Six agents with periodic broadcasts and ZOH control every `period`, delay `delay`,
    over 30 periods: the last signal row of each agent."""
    run = simulate(
        scenario(
            "consensus_six_agents_periodic",
            f"consensus.period={period!r}",
            f"monitoring={{mode: sampled, Ts: {period!r}, zoh_control: true}}",
            f"channel.delay.value={delay!r}",
            f"horizon={30 * period!r}",
        )
    )
    t = run.signals.column("t").to_numpy()
    last = t == t.max()
    return np.column_stack([run.signals.column(f"x_{d}").to_numpy()[last] for d in (1, 2)])


@pytest.mark.parametrize("period", [0.01, 0.1, 0.3, 0.125])
def test_a_delivery_due_at_a_tick_comes_first(period):
    """Delay = period: each message is due at the receiver's next tick, 0.060000000000000005
    for 0.05 + 0.01. Its run equals the one whose messages arrive 1e-9 of a period earlier,
    clearly before the tick (the ticks then use them either way); ordered by rounding, 160 of
    2,990 deliveries came after their tick and the states ended 1.9 % apart."""
    at_tick = final_states(period, period)
    before = final_states(period, period * (1 - 1e-9))
    assert np.allclose(at_tick, before, rtol=1e-6, atol=0.0)
