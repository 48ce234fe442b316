"""The exception hierarchy: every error etcsim raises on purpose derives from `EtcsimError`.

The CLI catches `EtcsimError` only. `ScenarioError` exits with status 2, every other subclass
with status 1; anything else is a bug and keeps its traceback.
"""

from __future__ import annotations

__all__ = [
    "EtcsimError",
    "FilterDivergence",
    "ScenarioError",
    "ScenarioWarning",
    "SchedulingError",
    "SolverError",
    "ZenoError",
]


class EtcsimError(Exception):
    """Base of every error raised on purpose; ``str()`` is one line starting with ``error:``."""

    def __str__(self) -> str:
        return f"error: {self.args[0] if self.args else ''}"


class ScenarioError(EtcsimError, ValueError):
    """Bad scenario input: names the file, the dotted key path and what was expected.

    Parameters
    ----------
    file : str
        The scenario file (or ``<command line>`` for an override).
    key : str
        Dotted key path of the offending entry; empty for whole-file problems.
    message : str
        What was expected and what was found.
    """

    def __init__(self, file: str, key: str, message: str) -> None:
        super().__init__(file, key, message)
        self.file = file
        self.key = key
        self.message = message

    def __str__(self) -> str:
        where = f"{self.file}: {self.key}" if self.key else self.file
        return f"error: {where}: {self.message}"


class ScenarioWarning(UserWarning):
    """A scenario rule the scenario chose to relax (``channel.mac.on_violation: warn``): the
    CLI prints it as one line ``warning: <file>: <key.path>: <message>``.

    Parameters
    ----------
    file : str
        The scenario file.
    key : str
        Dotted key path of the entry.
    message : str
        What was expected and what was found.
    """

    def __init__(self, file: str, key: str, message: str) -> None:
        super().__init__(f"{file}: {key}: {message}")


class SchedulingError(EtcsimError, RuntimeError):
    """Time would run backwards, or the engine's tie order was broken."""


class ZenoError(SchedulingError):
    """A trigger re-fired at the same instant more often than allowed.

    Parameters
    ----------
    agent : int
        The agent's 1-based id.
    t : float
        The instant, in seconds.
    trigger : str
        The trigger's name.
    value : float
        The trigger function's value after the last reset.
    count : int
        How many times it fired at that instant, or within `span`.
    span : float
        0 for refires at one instant; else the simulated time, in seconds, over which `count`
        firings accumulated (inter-event times shrinking towards an accumulation point).
    projected : float
        0, or the firings that the rate over `span`, scaled by the threshold's decay, projects
        to the horizon (more than ``solver.max_ticks``).
    """

    def __init__(
        self,
        agent: int,
        t: float,
        trigger: str,
        value: float,
        count: int,
        span: float = 0.0,
        projected: float = 0.0,
    ) -> None:
        # simpy re-raises a process's exception as type(exc)(*exc.args): keep args complete.
        super().__init__(agent, t, trigger, value, count, span, projected)
        self.agent, self.t, self.trigger, self.value, self.count = agent, t, trigger, value, count
        self.span, self.projected = span, projected

    def __str__(self) -> str:
        if self.projected > 0:
            return (
                f"error: zeno: agent {self.agent} fired trigger '{self.trigger}' {self.count} "
                f"times within {self.span:.3g} s up to t={self.t:.12g} s; at that rate, growing "
                f"as the threshold decays, it would fire {self.projected:.3g} times by the "
                "horizon, more than solver.max_ticks (accumulating events)"
            )
        if self.span > 0:
            return (
                f"error: zeno: agent {self.agent} fired trigger '{self.trigger}' {self.count} "
                f"times within {self.span:.3g} s up to t={self.t:.12g} s (accumulating events; "
                "see solver.zeno_burst)"
            )
        return (
            f"error: zeno: agent {self.agent} fired trigger '{self.trigger}' {self.count} times "
            f"at t={self.t:.12g} s (trigger value {self.value:.3g} after the last reset)"
        )


class FilterDivergence(EtcsimError, RuntimeError):
    """A filter's covariance stopped being symmetric positive definite during a run.

    Parameters
    ----------
    agent : int
        The agent's 1-based id.
    t : float
        The instant, in seconds.
    filter : str
        The filter's name (``ekf``, ``kf_ltv``).
    reason : str
        What the estimate's check found.
    """

    def __init__(self, agent: int, t: float, filter: str, reason: str) -> None:
        # simpy re-raises a process's exception as type(exc)(*exc.args): keep args complete.
        super().__init__(agent, t, filter, reason)
        self.agent, self.t, self.filter, self.reason = agent, t, filter, reason

    def __str__(self) -> str:
        return (
            f"error: filter '{self.filter}' of agent {self.agent} failed at t={self.t:.12g} s: "
            f"{self.reason}"
        )


class SolverError(EtcsimError, RuntimeError):
    """A segment's ODE solver failed, typically on a non-finite right-hand side.

    Parameters
    ----------
    t : float
        The instant the solver reached, in seconds.
    method : str
        The ``solver.method`` that failed.
    reason : str
        What the solver or the engine's check of the right-hand side found.
    agent : int, optional
        The agent's 1-based id, where the caller knows it (`for_agent`).
    """

    def __init__(self, t: float, method: str, reason: str, agent: int | None = None) -> None:
        # simpy re-raises a process's exception as type(exc)(*exc.args): keep args complete.
        super().__init__(t, method, reason, agent)
        self.t, self.method, self.reason, self.agent = t, method, reason, agent

    def for_agent(self, agent: int) -> SolverError:
        """The same failure, naming the agent whose segment it was (1-based id)."""
        return SolverError(self.t, self.method, self.reason, agent)

    def __str__(self) -> str:
        who = f" (agent {self.agent})" if self.agent is not None else ""
        return (
            f"error: solver {self.method} failed at t={self.t:.12g} s{who}: {self.reason}; "
            "check the model's right-hand side there, or solver.method"
        )
