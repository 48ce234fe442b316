"""Behaviours of ETC consensus (spec 02 §3-§4): one agent with replica and estimators, or the
whole network under continuous communication.

Agent i holds z = [x_i, xhat_i, xhat_ij (j in its possible senders), u_held (sampled ZOH only)].
Between jumps (Algorithm 2.1):

    x_i'    = A x_i + f(x_i, t) + B u_i
    xhat_i' = A xhat_i + f(xhat_i, t)           replica (2.25), reset to x_i at own broadcasts
    xhat_ij' = A xhat_ij + f(xhat_ij, t)        estimate (2.24), reset to the received x_j

with u_i = c K sum_j a_ij (s_i - xhat_ij), s_i = x_i for ETC-A (2.23) and periodic broadcasts,
s_i = xhat_i for ETC-B (2.61). Trigger (2.29): ||x_i - xhat_i|| - h_i(t) >= 0. With optional delay
compensation (spec 02 §4.7) a reception sets xhat_ij = Phi(t_recv; t_sent, x_j(t_sent)).
"""

from __future__ import annotations

import math

import numpy as np

from etcsim.consensus.model import AgentModel
from etcsim.engine.behaviour import (
    CompiledDerivative,
    LtiDynamics,
    Outgoing,
    PassiveDefaults,
    Reset,
    TickGrid,
    Trigger,
)
from etcsim.engine.settings import MonitoringSpec
from etcsim.triggers import state_error

__all__ = ["ConsensusAgent", "ConsensusNetwork"]


class ConsensusAgent:
    """One agent of the distributed network (see the module docstring).

    Parameters
    ----------
    agent : int
        0-based id.
    initial : ndarray, shape (N, n)
        Initial states of all agents; estimates start at their neighbours' true states.
    senders : sequence of int
        Every agent this one may hear over the run (union over scheduled topologies).
    weights : ndarray, shape (len(senders),)
        Current in-weights a_ij.
    model : AgentModel
        Dynamics (2.2).
    gain : ndarray, shape (m, n)
        c K.
    law : {"etc_a", "etc_b", "periodic"}
        ETC with law (2.23), ETC with law (2.61), or periodic broadcasts with law (2.23).
    threshold : callable
        h_i(t) (ETC only).
    period : float
        Broadcast period in s (periodic only).
    monitoring : MonitoringSpec, optional
        Exact (M1) or sampled (M2) trigger monitoring, optionally with ZOH control.
    delay_compensation : bool
        Propagate received states over the delay with the nominal model.
    ubar_step : float
        Step, in s, at which sup ||B u|| is sampled on every segment for the §6.5 bound;
        0 turns that diagnostic off.
    record_estimates : bool
        Report the neighbour estimates xhat_ij (`sample_estimates`).
    """

    def __init__(
        self,
        agent,
        initial,
        senders,
        weights,
        model: AgentModel,
        gain,
        law,
        *,
        threshold=None,
        period=math.inf,
        monitoring=None,
        delay_compensation=False,
        ubar_step=2e-4,
        record_estimates=True,
    ) -> None:
        self.agent = agent
        self.model = model
        self.gain = np.asarray(gain, dtype=float)
        self.law = law
        self.threshold = threshold
        # A constant threshold's value, which `_g` then reads instead of calling it.
        self._h = threshold.value if getattr(threshold, "kind", None) == "constant" else None
        self.period = period
        self.delay_compensation = delay_compensation
        self.ubar_step = ubar_step
        self.record_estimates = record_estimates
        self.senders = [int(j) for j in senders]
        monitoring = monitoring or MonitoringSpec()
        n, m = model.n, model.m
        self.n = n
        self._slot = {j: slice((2 + k) * n, (3 + k) * n) for k, j in enumerate(self.senders)}
        self._copies = 2 + len(self.senders)
        self.zoh = monitoring.mode == "sampled" and monitoring.zoh_control
        self.Ts = monitoring.Ts
        # Tick families: periodic broadcasts first, then ZOH control updates.
        self._grids = [TickGrid(period)] if law == "periodic" else []
        self._grids += [TickGrid(self.Ts)] if self.zoh else []
        n_state = (2 + len(self.senders)) * n
        self._u = slice(n_state, n_state + m) if self.zoh else None
        z0 = np.zeros(n_state + (m if self.zoh else 0))
        z0[:n] = z0[n : 2 * n] = initial[agent]
        for j, sl in self._slot.items():
            z0[sl] = initial[j]
        self.set_weights(weights)
        if self.zoh:
            z0[self._u] = self.control(z0)
        self.z0 = z0
        self.triggers = ()
        if law in ("etc_a", "etc_b"):
            self.triggers = (Trigger.monitored("state_error", self._g, monitoring, self.threshold),)
        self._ubar = 0.0
        self._t_last = 0.0
        self.intervals: list[tuple[float, float, float, float]] = []

    # --- layout -------------------------------------------------------------------------------

    def state(self, z: np.ndarray) -> np.ndarray:
        """x_i, shape (n,) or (n, k)."""
        return z[: self.n]

    def replica(self, z: np.ndarray) -> np.ndarray:
        """xhat_i."""
        return z[self.n : 2 * self.n]

    def estimate(self, z: np.ndarray, sender: int) -> np.ndarray:
        """xhat_ij for 0-based `sender`."""
        return z[self._slot[sender]]

    def _g(self, t, z):
        h = self._h if self._h is not None else self.threshold(t)
        if z.ndim == 1:
            # NOTE: one instant (root finding, restarts) skips the array path of `state_error`,
            # bitwise equal to it: up to two components in plain floats (one rounding per term
            # in any order), more by the same einsum sum. For performance: 6.6 us a call against
            # 10.6 us (issue 23); benchmark tools/bench/compare.py, workloads six_agents.
            n = self.n
            d = z[:n] - z[n : 2 * n]
            if n <= 2:
                return math.sqrt(sum(v * v for v in d.tolist())) - float(h)
            return math.sqrt(float(np.einsum("i,i->", d, d))) - float(h)
        return state_error(self.state(z), self.replica(z), h)

    # --- dynamics -----------------------------------------------------------------------------

    def set_weights(self, weights) -> None:
        """New in-weights: rebuilds the law's matrix and, when f is affine, the LTI dynamics.

        The law is linear in z: u_i = C z with C = c K [sum_j a_ij on own, -a_ij on xhat_ij].
        """
        self.weights = np.asarray(weights, dtype=float)
        model, n = self.model, self.n
        size = (2 + len(self.senders)) * n + (model.m if self.zoh else 0)
        law = np.zeros((model.m, size))
        own = slice(n, 2 * n) if self.law == "etc_b" else slice(0, n)
        law[:, own] = self.weights.sum() * self.gain
        for j, a in zip(self.senders, self.weights, strict=True):
            law[:, self._slot[j]] -= a * self.gain
        self._law = law
        self._lti = self._compiled = None
        if model.affine is None:
            return
        M = np.zeros((size, size))
        b = np.zeros(size)
        for sl in [slice(0, n), slice(n, 2 * n), *self._slot.values()]:
            M[sl, sl] = model.A
            b[sl] = model.affine
        if self.zoh:
            M[:n, self._u] = model.B
        else:
            M[:n] += model.B @ law
        self._lti = LtiDynamics(M, b)

    def control(self, z: np.ndarray) -> np.ndarray:
        """u_i of law (2.23) or (2.61) on the current estimates; z of shape (n_z,) or (n_z, k)."""
        return self._law @ z

    def applied_control(self, z: np.ndarray) -> np.ndarray:
        """The input acting on x_i: the held sample under ZOH, else the law itself."""
        return z[self._u] if self.zoh else self.control(z)

    def lti(self) -> LtiDynamics | None:
        """Exact LTI segments when f is affine (zero or a constant drift)."""
        return self._lti

    def compiled(self) -> CompiledDerivative | None:
        """`derivative` compiled, for the §2.7 sine term (`etcsim.consensus.compiled`)."""
        if self.model.sine is None:
            return None
        if self._compiled is None:
            from etcsim.consensus.compiled import pack_sine_network, sine_network

            k_out, k_in, gain = self.model.sine
            u_start = self._u.start if self.zoh else -1
            params = pack_sine_network(
                self.model.A, self.model.B, self._law, self._copies, k_out, k_in, gain, u_start
            )
            self._compiled = CompiledDerivative(sine_network, params)
        return self._compiled

    def derivative(self, t: float, z: np.ndarray) -> np.ndarray:
        """dz/dt between jumps (module docstring), on all copies at once.

        NOTE: f runs once on the (n, copies) matrix of own state, replica and estimates, and
        ``A x`` for every copy is one batched product (one gemv per copy inside numpy, so each
        copy is bitwise the per-copy ``model.nominal``): the per-copy calls were most of the
        run time of a nonlinear run, and bitwise equality keeps event times identical. The
        benchmark is tools/bench/compare.py, workloads six_agents (issue 14; the sine term now
        runs `compiled`, expression terms and ``solver.compiled=false`` this path): one call
        takes 11 us against 26 us per copy on six agents (issue 23).
        """
        model, n, k = self.model, self.n, self._copies
        x = z[: k * n].reshape(k, n)
        dz = np.zeros(z.shape)
        dz[: k * n] = ((model.A @ x[:, :, None])[:, :, 0] + model.f(x.T, t).T).reshape(-1)
        dz[:n] += model.B @ self.applied_control(z)
        return dz

    def next_tick(self, after: float) -> float:
        """Periodic broadcasts and/or ZOH control updates."""
        return min((grid.next(after) for grid in self._grids), default=math.inf)

    # --- jumps --------------------------------------------------------------------------------

    def _broadcast(self, z: np.ndarray) -> Reset:
        z = z.copy()
        z[self.n : 2 * self.n] = z[: self.n]
        return Reset(z, (Outgoing("state", z[: self.n].copy(), 64 * self.n),))

    def on_trigger(self, t: float, z: np.ndarray, name: str) -> Reset:
        """Trigger (2.29) fired: record the interval for §6.5, broadcast, reset the replica.

        The records keep ||e_i|| and h_i(t) just before the reset (the top of each saw-tooth).
        """
        h = float(self.threshold(t))
        if self.ubar_step > 0:
            self.intervals.append((self._t_last, t, self._ubar, h))
        self._t_last, self._ubar = t, 0.0
        e = float(np.linalg.norm(self.state(z) - self.replica(z)))
        reset = self._broadcast(z)
        return Reset(reset.z, reset.outbox, {"e_norm": e, "h": h})

    def refresh(self, t: float, z: np.ndarray, kind: str) -> Reset:
        """The queued state goes on the air now (``channel.queue.refresh: transmit``): the
        state of now, the replica reset to it; the error restarts from 0 here."""
        self._t_last, self._ubar = t, 0.0
        return self._broadcast(z)

    def on_tick(self, t: float, z: np.ndarray) -> Reset:
        """Periodic broadcast and/or ZOH control update."""
        reset = Reset(z)
        if self.law == "periodic" and self._grids[0].contains(t):
            reset = self._broadcast(z)
        if self.zoh and self._grids[-1].contains(t):
            z = reset.z.copy()
            z[self._u] = self.control(z)
            reset = Reset(z, reset.outbox)
        return reset

    def on_message(self, t: float, z: np.ndarray, msg) -> Reset:
        """(2.24): xhat_ij = x_j(t_j,k), or its nominal propagation over the delay."""
        z = z.copy()
        value = msg.payload
        if self.delay_compensation:
            value = self.model.flow(value, msg.t_sent, t)
        z[self._slot[msg.src]] = value
        return Reset(z)

    def on_topology(self, t: float, z: np.ndarray, adjacency: np.ndarray) -> Reset:
        """New in-weights from row `agent` of the adjacency matrix."""
        self.set_weights(adjacency[self.agent, self.senders])
        return Reset(z)

    def observe(self, seg, t0: float, t1: float) -> None:
        """Track sup ||B u_i|| over the current inter-event interval (spec 02 §6.5)."""
        if t1 <= t0 or self.ubar_step == 0:
            return
        times = np.linspace(t0, t1, max(2, math.ceil((t1 - t0) / self.ubar_step) + 1))
        bu = self.model.B @ self.applied_control(seg(times))
        self._ubar = max(self._ubar, float(np.sqrt((bu * bu).sum(axis=0)).max()))

    def report(self) -> dict:
        """Inter-event intervals (t_k, t_k+1, sup ||B u||, h(t_k+1)) of this agent."""
        return {"intervals": self.intervals}

    def sample(self, t, z):
        """x, xhat, u, ||e|| and h on the output grid."""
        x, x_hat = self.state(z), self.replica(z)
        columns = {
            "x": x.T,
            "xhat": x_hat.T,
            "u": self.applied_control(z).T,
            "e_norm": np.linalg.norm(x - x_hat, axis=0),
        }
        if self.threshold is not None:
            columns["h"] = np.broadcast_to(self.threshold(t), np.shape(t))
        return {self.agent: columns}

    def sample_estimates(self, t, z) -> dict[int, np.ndarray]:
        """xhat_ij (2.24) of every possible sender j on the output grid, shape (k, n) each."""
        if not self.record_estimates:
            return {}
        return {j: self.estimate(z, j).T for j in self.senders}

    def position(self, z: np.ndarray) -> np.ndarray:
        """The state x_i (its first components are positions in the vehicle examples)."""
        return self.state(z)


class ConsensusNetwork(PassiveDefaults):
    """Continuous communication, protocol (2.3): the whole network as one ODE, no messages.

    x' = (I ⊗ A) x + g(x, t) + (L ⊗ B c K) x, stacked over agents.
    """

    triggers = ()

    def __init__(self, initial: np.ndarray, adjacency: np.ndarray, model: AgentModel, gain):
        self.agent = 0
        self.model = model
        self.gain = np.asarray(gain, dtype=float)
        self.N, self.n = initial.shape
        self.z0 = initial.reshape(-1).astype(float)
        self.on_topology(0.0, self.z0, adjacency)

    def on_topology(self, t, z, adjacency) -> Reset:
        """New Laplacian."""
        self.laplacian = np.diag(adjacency.sum(axis=1)) - adjacency
        self._coupling = np.kron(self.laplacian, self.model.B @ self.gain)
        self._lti = None
        if self.model.affine is not None:
            M = np.kron(np.eye(self.N), self.model.A) + self._coupling
            self._lti = LtiDynamics(M, np.tile(self.model.affine, self.N))
        return Reset(z)

    def lti(self) -> LtiDynamics | None:
        """LTI when f is affine."""
        return self._lti

    def _inputs(self, z):
        x = z.reshape(self.N, self.n, -1)
        diff = np.einsum("ij,jnk->ink", self.laplacian, x)
        return np.einsum("mn,ink->imk", self.gain, diff)

    def derivative(self, t, z):
        """The stacked closed loop (2.3)."""
        x = z.reshape(self.N, self.n)
        # As in `ConsensusAgent.derivative`: one batched product and one call of f.
        drift = (self.model.A @ x[:, :, None])[:, :, 0] + self.model.f(x.T, t).T
        return drift.reshape(-1) + self._coupling @ z

    def on_trigger(self, t, z, name):  # pragma: no cover - no triggers
        raise AssertionError("continuous communication has no triggers")

    on_tick = on_message = on_trigger

    def sample(self, t, z):
        """Per-agent state and input."""
        x = z.reshape(self.N, self.n, -1)
        u = self._inputs(z)
        return {i: {"x": x[i].T, "u": u[i].T} for i in range(self.N)}
