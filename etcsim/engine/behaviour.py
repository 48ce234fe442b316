"""The contract between the engine and a mechanism: a passive behaviour object.

A behaviour never sees the simpy environment, never yields and never draws from a global random
generator (style C1). The engine propagates its local state ``z`` between discontinuities and
calls one hook at each of them; every hook returns a `Reset`, the new state and the messages to
broadcast, which the engine sends.

Rules a behaviour follows:

1. ``derivative(t, z)`` is smooth between discontinuities and depends on nothing outside ``z``
   and ``t``.
2. ``lti()`` returns the segment dynamics ``dz/dt = M z + b`` when they are linear and time
   invariant until the next discontinuity (the engine then propagates exactly with a matrix
   exponential), otherwise ``None``. It may change only at a discontinuity.
3. Each `Trigger` function ``g(t, Z)`` accepts ``t`` of shape ``()`` or ``(k,)`` and ``Z`` of
   shape ``(n,)`` or ``(n, k)``; ``g < 0`` is quiet and ``g >= 0`` fires. Exact triggers are
   located by root finding; sampled ones are tested every ``period`` seconds.
4. ``next_tick(after)`` returns the first own tick strictly after ``after`` (``math.inf`` if
   none). Ticks are the behaviour's periodic actions (an MPC solve, a periodic broadcast).
5. ``on_trigger``, ``on_tick``, ``on_message`` and ``on_topology`` are called at the exact
   instant, with the state just before the reset, and return a `Reset`. ``on_topology`` is
   needed only by mechanisms that accept scheduled topology changes.
6. ``sample(t, Z)`` maps agent ids (0-based) to named signal columns on the output grid; an agent
   that is not a vehicle (a fusion centre, a whole-network reference) may report several ids.
7. ``position(z)`` returns the agent's position for distance-dependent channels, or ``None``.
8. Optional: ``observe(seg, t0, t1)`` is called with each finished segment and the span it was
   used for, before the restart at ``t1`` (for statistics along the dense solution, such as the
   sup of an input); ``report()`` returns a JSON-able dict of what it gathered, after the run.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Literal, Protocol

import numpy as np

__all__ = [
    "Behaviour",
    "LtiDynamics",
    "Outgoing",
    "Reset",
    "Trigger",
    "next_multiple",
    "on_grid",
]

TriggerFunction = Callable[[float | np.ndarray, np.ndarray], np.ndarray]


@dataclass(frozen=True, slots=True)
class Trigger:
    """A named trigger: ``g(t, z) >= 0`` fires (style C4).

    Parameters
    ----------
    name : str
        Name used in the event log and in error messages.
    g : callable
        Vectorised trigger function, see rule 3 of this module.
    mode : {"exact", "sampled"}
        Located continuously by root finding, or tested every `period` seconds.
    period : float, optional
        Sampling period in seconds, required in sampled mode.
    scale : callable, optional
        The trigger's threshold value at ``t`` (scalar or array), e.g. ``h_i(t)`` of (2.29):
        the engine's invariant check ``g <= solver.invariant_tol * |scale(t)|`` is relative to
        it. None means 1 (an absolute tolerance).
    """

    name: str
    g: TriggerFunction
    mode: Literal["exact", "sampled"] = "exact"
    period: float | None = None
    scale: Callable[[float | np.ndarray], np.ndarray] | None = None

    def __post_init__(self) -> None:
        if self.mode == "sampled" and not (self.period and self.period > 0):
            raise ValueError(f"sampled trigger '{self.name}' needs a positive period")


@dataclass(frozen=True, slots=True)
class Outgoing:
    """A message a behaviour asks the engine to broadcast to all its out-neighbours."""

    kind: str
    payload: np.ndarray
    size_bits: int


@dataclass(frozen=True, slots=True)
class Reset:
    """What a hook returns: the state just after the discontinuity and the messages to send."""

    z: np.ndarray
    outbox: tuple[Outgoing, ...] = field(default=())


@dataclass(frozen=True, slots=True)
class LtiDynamics:
    """Affine time-invariant segment dynamics dz/dt = matrix @ z + offset."""

    matrix: np.ndarray
    offset: np.ndarray


class Behaviour(Protocol):
    """What a mechanism provides per simulated process; see the module rules."""

    agent: int
    z0: np.ndarray
    triggers: tuple[Trigger, ...]

    def lti(self) -> LtiDynamics | None: ...

    def derivative(self, t: float, z: np.ndarray) -> np.ndarray: ...

    def next_tick(self, after: float) -> float: ...

    def on_trigger(self, t: float, z: np.ndarray, name: str) -> Reset: ...

    def on_tick(self, t: float, z: np.ndarray) -> Reset: ...

    def on_message(self, t: float, z: np.ndarray, msg) -> Reset: ...

    def on_topology(self, t: float, z: np.ndarray, adjacency: np.ndarray) -> Reset: ...

    def sample(self, t: np.ndarray, z: np.ndarray) -> Mapping[int, Mapping[str, np.ndarray]]: ...

    def position(self, z: np.ndarray) -> np.ndarray | None: ...


def on_grid(t: float, period: float) -> bool:
    """Whether `t` is one of the instants k * period (to a relative 1e-6 of the period).

    A behaviour with several tick families (say MPC ticks and periodic broadcasts) uses it in
    ``on_tick`` to tell which of them is due.
    """
    return abs(t / period - round(t / period)) < 1e-6


def next_multiple(after: float, period: float) -> float:
    """First instant k * period (k integer >= 1) strictly after `after`, without drift."""
    if not math.isfinite(period):
        return math.inf
    k = math.floor(after / period + 1e-9) + 1
    return max(k, 1) * period
