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
9. Optional: ``on_start(t0, z0)`` is called once at the start, for every agent in agent order
   before any agent plans; its broadcasts go out at ``t0`` and are counted like any other.
10. Optional late ticks: a `TickGrid` attribute ``late_ticks`` and ``on_late_tick(t, z)``. A late
    tick runs after every delivery and every ordinary tick of its instant (a priority class of
    its own, see `etcsim.engine.agent.Priority`), for a fusion step "at t_k, after all that
    arrived at t_k"; its first instant may be ``t0`` itself, after the start hooks' broadcasts
    with no delay have been delivered.
11. ``derivative``, the trigger functions and ``sample`` may read attributes that change only
    inside hooks (gains, held inputs, a filter's matrices): the state ``z`` holds only what
    evolves continuously. Large matrices must not be integrated entries of ``z``; with an
    implicit method such as LSODA they multiply the cost of every segment.
12. ``sample`` of a segment runs before the hooks at its end: signals on the output grid are
    right-continuous, a grid instant that is also an event instant shows the values after
    the hooks. Values just before a reset go into the hook's ``Reset.record``.
13. Optional: ``sample_estimates(t, Z)`` maps each neighbour (0-based) whose state the agent
    estimates to that estimate on the output grid, shape ``(k,)`` or ``(k, d)`` for ``t`` of
    shape ``(k,)``, with the timing of rule 12; every estimate of a run has one shape, and an
    empty mapping records nothing. The estimates are the behaviour's ``agent``'s. The engine
    keeps one row per (t, agent, neighbour) in the run's estimates table: estimates exist per
    link, so one signal column per possible neighbour (NaN in the rows of agents that do not
    hear it) would grow with the square of the number of agents.
14. Optional: ``compiled()`` returns a `CompiledDerivative`, the right-hand side ``derivative``
    as a numba-compiled function, or ``None`` when the behaviour has none, for the whole run;
    its parameters may change only at a discontinuity. With ``solver.method`` RK45 and
    ``solver.compiled`` on, the engine steps the nonlinear segments of a behaviour that has one
    in compiled code (`etcsim.engine.compiled`); the choice is made once, when the agent starts.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Literal, Protocol

import numpy as np

__all__ = [
    "Behaviour",
    "CompiledDerivative",
    "LtiDynamics",
    "Outgoing",
    "PassiveDefaults",
    "Reset",
    "TickGrid",
    "Trigger",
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

    @classmethod
    def monitored(cls, name: str, g: TriggerFunction, monitoring, scale=None) -> Trigger:
        """The trigger `g` as a scenario's ``monitoring`` section asks: exact, or sampled every
        ``monitoring.Ts`` seconds (`etcsim.engine.settings.MonitoringSpec`)."""
        sampled = monitoring.mode == "sampled"
        return cls(name, g, monitoring.mode, monitoring.Ts if sampled else None, scale)


@dataclass(frozen=True, slots=True)
class CompiledDerivative:
    """``derivative(t, z)`` as ``rhs(t, z, params, dz)``, a numba-compiled function (rule 14).

    Parameters
    ----------
    rhs : numba dispatcher
        Writes dz/dt into ``dz``; compiled at module level with
        ``njit(etcsim.engine.compiled.RHS_SIGNATURE, cache=True)``.
    params : ndarray, shape (p,)
        Everything `rhs` reads besides ``t`` and ``z``, packed in one contiguous float array
        (integers as floats), fixed until the next discontinuity.
    """

    rhs: Callable
    params: np.ndarray


@dataclass(frozen=True, slots=True)
class Outgoing:
    """A message a behaviour asks the engine to send.

    Parameters
    ----------
    kind : str
        Message kind; the receiver's stale policy keeps the newest per sender and kind.
    payload : ndarray
        The content.
    size_bits : int
        Size on the channel, in bits.
    to : tuple of int, optional
        0-based receivers, a subset of the sender's out-neighbours (an address that is not one
        is an engine error); None sends to every out-neighbour. Either way the send is one
        ``broadcast`` event.
    """

    kind: str
    payload: np.ndarray
    size_bits: int
    to: tuple[int, ...] | None = None


@dataclass(frozen=True, slots=True)
class Reset:
    """What a hook returns: the state just after the discontinuity and the messages to send.

    ``record`` maps names to values that exist only at this event (a trigger statistic, an
    innovation, the error norm just before a reset): scalars or 1-D arrays, collected with the
    instant, the agent and the hook into the run's records table (``records.parquet``).
    """

    z: np.ndarray
    outbox: tuple[Outgoing, ...] = field(default=())
    record: Mapping[str, float | np.ndarray] | None = None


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


class PassiveDefaults:
    """The hooks most behaviours leave passive, written once: nonlinear dynamics (`lti` is
    None), no ticks of its own (`next_tick` is inf), no position (a ``distance`` delay model
    needs one). A behaviour that has them overrides these methods."""

    def lti(self) -> LtiDynamics | None:
        """No affine dynamics: segments are integrated (rule 2)."""
        return None

    def next_tick(self, after: float) -> float:
        """No ticks of its own."""
        return math.inf

    def position(self, z: np.ndarray) -> np.ndarray | None:
        """No position."""
        return None


@dataclass(frozen=True, slots=True)
class TickGrid:
    """The instants ``offset + k * period``, k = 0, 1, 2, ..., with an absolute tolerance.

    A behaviour with several tick families (MPC ticks and periodic broadcasts, say) answers
    `next_tick` with the earliest of their `next` and tells in ``on_tick`` which of them are due
    with `contains`.

    Parameters
    ----------
    period : float
        Spacing, in seconds; ``math.inf`` for a grid with the single instant `offset`.
    offset : float
        The first instant, in seconds.
    tol : float
        Two instants closer than this are one, in seconds.
    """

    period: float
    offset: float = 0.0
    tol: float = 1e-9

    def __post_init__(self) -> None:
        if not self.period > 0:
            raise ValueError(f"tick grid period must be positive, found {self.period!r}")

    def _at(self, k: int) -> float:
        return self.offset + k * self.period if k else self.offset

    def next(self, after: float) -> float:
        """The first instant strictly after `after` (beyond `tol`), without drift."""
        return self.first(after + 2 * self.tol)

    def first(self, at_or_after: float) -> float:
        """The first instant at `at_or_after` (within `tol`) or later."""
        if at_or_after <= self.offset + self.tol:
            return self.offset
        if not math.isfinite(self.period):
            return math.inf
        k = math.ceil((at_or_after - self.tol - self.offset) / self.period)
        while self._at(k) < at_or_after - self.tol:
            k += 1
        while k > 0 and self._at(k - 1) >= at_or_after - self.tol:
            k -= 1
        return self._at(k)

    def contains(self, t: float) -> bool:
        """Whether `t` is an instant of the grid, within `tol`."""
        if not math.isfinite(self.period):
            return abs(t - self.offset) <= self.tol
        k = max(round((t - self.offset) / self.period), 0)
        return abs(t - self._at(k)) <= self.tol
