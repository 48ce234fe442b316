"""A ``traffic`` agent: no dynamics, a ``data`` message at each of its arrival instants.

The arrivals are drawn before the run (the Poisson process of the agent's own stream on
``[start, stop)``, or the scripted instants), so `next_tick` is a pure lookup (behaviour
rule 4). An arrival at t0 is sent by the start hook.
"""

from __future__ import annotations

import math
from bisect import bisect_right

import numpy as np

from etcsim.engine.behaviour import LtiDynamics, Outgoing, PassiveDefaults, Reset

__all__ = ["TrafficSource", "poisson_arrivals"]

_STILL = LtiDynamics(np.zeros((1, 1)), np.zeros(1))


def poisson_arrivals(rate: float, start: float, stop: float, rng: np.random.Generator):
    """The instants of a Poisson process of `rate` (1/s) on ``[start, stop)``, drawn as
    exponential gaps from `rng` in order.

    Parameters
    ----------
    rate : float
        Arrivals per second (0: none).
    start, stop : float
        The window, in s.
    rng : numpy.random.Generator
        The agent's stream.
    """
    times, t = [], start
    if rate <= 0.0:
        return times
    while True:
        t += rng.exponential(1.0 / rate)
        if t >= stop:
            return times
        times.append(t)


class TrafficSource(PassiveDefaults):
    """Agent `agent` (0-based) sending ``data`` with `numbers` payload numbers at `arrivals`
    (sorted, s), at a fixed `position` (or none).

    Its state is one constant zero (spec 07 §8): every segment is exact and empty.
    """

    triggers = ()
    z0 = np.zeros(1)

    def __init__(self, agent: int, arrivals, numbers: int, position=None) -> None:
        self.agent = agent
        self.arrivals = sorted(float(t) for t in arrivals)
        self.numbers = numbers
        self._position = None if position is None else np.asarray(position, dtype=float)
        self.sent = 0

    def lti(self) -> LtiDynamics:
        """Nothing moves."""
        return _STILL

    def derivative(self, t, z):
        """Nothing moves."""
        return np.zeros_like(z)

    def position(self, z) -> np.ndarray | None:
        """The fixed position, when the scenario gives positions."""
        return self._position

    def next_tick(self, after: float) -> float:
        """The first arrival after `after`."""
        k = bisect_right(self.arrivals, after)
        return self.arrivals[k] if k < len(self.arrivals) else math.inf

    def _data(self) -> Outgoing:
        self.sent += 1
        return Outgoing("data", np.zeros(self.numbers), 64 + 32 * self.numbers)

    def on_start(self, t0: float, z: np.ndarray) -> Reset:
        """An arrival at t0 is sent now."""
        return Reset(z, (self._data(),) if self.arrivals[:1] == [t0] else ())

    def on_tick(self, t: float, z: np.ndarray) -> Reset:
        """An arrival: one ``data`` message."""
        return Reset(z, (self._data(),))

    def on_message(self, t, z, msg) -> Reset:
        """Received data changes nothing: the medium's rows are the result."""
        return Reset(z)

    def sample(self, t, z):
        """No signals of its own: the run's results are its event rows."""
        return {self.agent: {}}
