"""Behaviours of cooperative path following (spec 03 §5): vehicles with MPC, or the ideal
coordination model, each with its ETC replica and neighbour estimates. The graph is fixed
(assumption A1.2; the scenario check refuses topology events), so no behaviour here
implements ``on_topology``.

``cpf`` vehicle, z = [core, gammahat_i, gammahat_ij (j in N_i)], core = [x, y, w_x, w_y, psi, gamma,
u, r, v_gamma, v_c]. Between ticks the inputs are held (ZOH) and the unicycle is linear in
w = u (cos psi, sin psi): x' = w_x, y' = w_y, w' = r S w, psi' = r, gamma' = v_gamma, and every
estimate runs on the nominal model gammahat' = v_d(gammahat) (3.31), (3.32). With a constant
v_d each segment is linear time invariant and propagated exactly. At every tick (Algorithm 3.1,
steps 4-7) the vehicle computes v_c (3.26), its speed u = g (v_d + v_c) (3.39), the path error
and the MPC input (v_gamma, r), the auxiliary law (3.45) standing in when IPOPT fails.

``coordination`` agent, z = [gamma, gammahat_i, gammahat_ij]: ideal path following (3.19),
gamma' = v_d + v_c with v_c evaluated continuously (a nonlinear segment, solve_ivp).

Trigger (3.33)-(3.34): |gamma_i - gammahat_i| - eta_i(t) >= 0 broadcasts gamma_i and resets the
replica. A reception applies the delay-compensated reset (3.36):
gammahat_ij = Phi(t_recv - t_sent; gamma_j(t_sent)), the nominal flow (gamma + v_d dt if constant).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from etcsim.cpf.coordination import correction_speed
from etcsim.cpf.vehicle import CORE, VehicleCore, core_index
from etcsim.engine.behaviour import (
    CompiledDerivative,
    LtiDynamics,
    Outgoing,
    PassiveDefaults,
    Reset,
    TickGrid,
    Trigger,
)

__all__ = [
    "CoordinationAgent",
    "CpfCoordinationNetwork",
    "CpfNetwork",
    "CpfVehicle",
    "EtcSettings",
]


class _HeldInputs:
    """Segments under held (ZOH) inputs: exact LTI dynamics rebuilt at every tick.

    With a varying desired speed the estimators gammahat' = v_d(gammahat) at ``_nominal`` are
    nonlinear: the segments then go to solve_ivp, with the linear part kept in ``_lti``.
    """

    _lti: LtiDynamics
    _nominal: list[int] = []
    speed = None

    def lti(self) -> LtiDynamics | None:
        """Exact segments under the held inputs, when the desired speed is constant."""
        return self._lti if not self._nominal else None

    def derivative(self, t, z):
        """dz/dt of the current segment."""
        dz = self._lti.matrix @ z + self._lti.offset
        if self._nominal:
            dz[self._nominal] += self.speed(z[self._nominal])
        return dz


@dataclass(frozen=True)
class EtcSettings:
    """What every CPF/coordination agent shares about communication and estimation.

    Attributes
    ----------
    comm : CommSpec
        Mode (etc, periodic, continuous) and period.
    speed : DesiredSpeed
        v_d(gamma), the estimators' nominal model.
    threshold : callable
        eta(t) of the trigger (3.33).
    monitoring : MonitoringSpec
        Exact or sampled trigger monitoring.
    init : {"exact", "zero"}
        Estimator initialisation (spec 03 §7.4).
    compensation : bool
        Delay-compensated resets (3.36).
    record_estimates : bool
        Report the estimates gammahat_ij (`sample_estimates`).
    """

    comm: object
    speed: object
    threshold: object
    monitoring: object
    init: str = "exact"
    compensation: bool = True
    record_estimates: bool = True


class _Etc:
    """Replica, estimates, trigger and messages shared by both ETC behaviours.

    Layout: the replica at ``offset`` and one estimate per neighbour after it.
    """

    def _setup_etc(self, agent, offset, neighbours, weights, gamma0_all, etc: EtcSettings):
        self.agent, self.speed = agent, etc.speed
        self.record_estimates = etc.record_estimates
        comm, threshold, monitoring = etc.comm, etc.threshold, etc.monitoring
        compensation, init = etc.compensation, etc.init
        self.neighbours = [int(j) for j in neighbours]
        self.weights = np.asarray(weights, dtype=float)
        self.comm, self.threshold, self.compensation = comm, threshold, compensation
        self._comm_grid = TickGrid(comm.period) if comm.mode == "periodic" else None
        self._hat = offset
        self._slot = {j: offset + 1 + k for k, j in enumerate(self.neighbours)}
        self.triggers = ()
        if comm.mode == "etc":
            self.triggers = (Trigger.monitored("gamma_error", self._g, monitoring, threshold),)
        values = np.zeros(1 + len(self.neighbours))
        if init == "exact":
            values[0] = gamma0_all[agent]
            values[1:] = [gamma0_all[j] for j in self.neighbours]
        return values

    def _g(self, t, z):
        return np.abs(z[self._gamma] - z[self._hat]) - self.threshold(t)

    def estimates(self, z) -> np.ndarray:
        """gammahat_ij for every neighbour j, in `neighbours` order."""
        return z[[self._slot[j] for j in self.neighbours]] if self.neighbours else np.zeros(0)

    def _estimator_slots(self) -> list[int]:
        return [self._hat, *self._slot.values()]

    def _estimator_offsets(self, b: np.ndarray) -> None:
        """Constant v_d: the estimators' rate is an offset of the LTI segment."""
        if self.speed.constant is not None:
            b[self._estimator_slots()] = self.speed.constant

    def _broadcast(self, z) -> Reset:
        z = z.copy()
        z[self._hat] = z[self._gamma]
        return Reset(z, (Outgoing("gamma", np.array([z[self._gamma]]), 64),))

    def refresh(self, t, z, kind) -> Reset:
        """The queued gamma goes on the air now (``channel.queue.refresh: transmit``): gamma_i
        of now, the replica reset to it."""
        return self._broadcast(z)

    def on_trigger(self, t, z, name) -> Reset:
        """(3.34): broadcast gamma_i and reset the replica; records |gamma_i - gammahat_i| and
        eta_i(t) just before the reset (the top of each saw-tooth)."""
        err = float(abs(z[self._gamma] - z[self._hat]))
        reset = self._broadcast(z)
        return Reset(reset.z, reset.outbox, {"gamma_err": err, "eta": float(self.threshold(t))})

    def on_message(self, t, z, msg) -> Reset:
        """(3.36): reset gammahat_ij, compensating the transport delay with the nominal model."""
        z = z.copy()
        value = float(msg.payload[0])
        if self.compensation:
            value = self.speed.flow(value, t - msg.t_sent)
        z[self._slot[msg.src]] = value
        return Reset(z)

    def _etc_columns(self, t, z) -> dict[str, np.ndarray]:
        out = {"gamma_hat": z[self._hat], "gamma_err": np.abs(z[self._gamma] - z[self._hat])}
        if self.comm.mode == "etc":
            out["eta"] = np.broadcast_to(self.threshold(t), np.shape(t))
        return out

    def sample_estimates(self, t, z) -> dict[int, np.ndarray]:
        """gammahat_ij (3.31) of every neighbour j on the output grid, shape (k,) each."""
        if not self.record_estimates:
            return {}
        return {j: z[self._slot[j]] for j in self.neighbours}

    def _comm_tick(self, after: float) -> float:
        return self._comm_grid.next(after) if self._comm_grid is not None else math.inf

    def _periodic_due(self, t) -> bool:
        return self._comm_grid is not None and self._comm_grid.contains(t)


class CpfVehicle(_HeldInputs, _Etc):
    """A vehicle of the full loop: `VehicleCore` plus ETC (see the module docstring)."""

    def __init__(
        self, core: VehicleCore, pose0, gamma0_all, neighbours, weights, *, tick, etc: EtcSettings
    ) -> None:
        self.core, self.ticks = core, TickGrid(tick)
        self._gamma = core_index("gamma")
        n_core = len(CORE)
        state = self._setup_etc(core.index, n_core, neighbours, weights, gamma0_all, etc)
        z0 = np.concatenate([core.initial(*pose0, gamma0_all[core.index]), state])
        z0[:n_core] = core.tick(0.0, z0[:n_core], self.estimates(z0), self.weights)
        self.z0 = z0
        self._nominal = [] if etc.speed.constant is not None else self._estimator_slots()
        self._rebuild(z0)

    def _rebuild(self, z) -> None:
        n = len(z)
        M, b = np.zeros((n, n)), np.zeros(n)
        m, bc = self.core.lti_block(z[: len(CORE)])
        M[: len(CORE), : len(CORE)], b[: len(CORE)] = m, bc
        self._estimator_offsets(b)
        self._lti = LtiDynamics(M, b)

    def next_tick(self, after: float) -> float:
        """MPC ticks every delta, and periodic broadcasts."""
        return min(self.ticks.next(after), self._comm_tick(after))

    def on_tick(self, t, z) -> Reset:
        """Periodic broadcast if due, then Algorithm 3.1 steps 4-7 at MPC ticks."""
        reset = self._broadcast(z) if self._periodic_due(t) else Reset(z)
        z = reset.z
        if self.ticks.contains(t):
            z = z.copy()
            z[: len(CORE)] = self.core.tick(t, z[: len(CORE)], self.estimates(z), self.weights)
            self._rebuild(z)
        return Reset(z, reset.outbox)

    def sample(self, t, z):
        """Pose, inputs, path error, V, gamma and estimation errors."""
        columns = self.core.columns(t, z[: len(CORE)])
        columns.update(self._etc_columns(t, z))
        return {self.agent: columns}

    def position(self, z):
        """(x, y) in metres."""
        return z[[core_index("x"), core_index("y")]]

    def report(self) -> dict:
        """The core's tick log."""
        return self.core.report()


class CpfNetwork(_HeldInputs, PassiveDefaults):
    """Continuous (oracle) communication for the full loop: every core reads the true gammas."""

    triggers = ()

    def __init__(self, cores, poses, gamma0, adjacency, tick) -> None:
        self.agent, self.cores, self.ticks = 0, cores, TickGrid(tick)
        self.adjacency = adjacency
        self.z0 = np.concatenate(
            [c.initial(*p, g) for c, p, g in zip(cores, poses, gamma0, strict=True)]
        )
        self.z0 = self._tick(0.0, self.z0)

    def _split(self, z):
        n = len(CORE)
        return [z[k * n : (k + 1) * n] for k in range(len(self.cores))]

    def _tick(self, t, z):
        parts = self._split(z)
        gammas = np.array([p[core_index("gamma")] for p in parts])
        out = []
        for core, zc in zip(self.cores, parts, strict=True):
            nb = np.flatnonzero(self.adjacency[core.index])
            out.append(core.tick(t, zc, gammas[nb], self.adjacency[core.index, nb]))
        z = np.concatenate(out)
        n = len(z)
        M, b = np.zeros((n, n)), np.zeros(n)
        k = len(CORE)
        for i, (core, zc) in enumerate(zip(self.cores, out, strict=True)):
            m, bc = core.lti_block(zc)
            M[i * k : (i + 1) * k, i * k : (i + 1) * k], b[i * k : (i + 1) * k] = m, bc
        self._lti = LtiDynamics(M, b)
        return z

    def next_tick(self, after):
        """MPC ticks."""
        return self.ticks.next(after)

    def on_tick(self, t, z) -> Reset:
        """Every vehicle's tick with oracle neighbour parameters."""
        return Reset(self._tick(t, z))

    def on_trigger(self, t, z, name):  # pragma: no cover - no triggers
        raise AssertionError("continuous communication has no triggers")

    on_message = on_trigger

    def sample(self, t, z):
        """Per-vehicle core signals."""
        k = len(CORE)
        return {c.index: c.columns(t, z[c.index * k : (c.index + 1) * k]) for c in self.cores}

    def report(self) -> dict:
        """Every core's tick log."""
        return {"ticks": [row for c in self.cores for row in c.ticks]}


class CoordinationAgent(_Etc, PassiveDefaults):
    """Ideal path following (3.19) with ETC: gamma' = v_d + v_c, v_c from (3.26) continuously."""

    def __init__(
        self, agent, gamma0_all, neighbours, weights, *, k_c, mu, etc: EtcSettings
    ) -> None:
        self.k_c, self.mu = k_c, mu
        self._gamma = 0
        self._compiled = None
        state = self._setup_etc(agent, 1, neighbours, weights, gamma0_all, etc)
        self.z0 = np.concatenate([[gamma0_all[agent]], state])

    def v_c(self, z):
        """(3.26) on the current estimates."""
        return correction_speed(
            z[0], self.estimates(z), self.weights, self.speed, self.k_c, self.mu
        )

    def compiled(self) -> CompiledDerivative | None:
        """`derivative` compiled for a constant v_d (`etcsim.cpf.compiled`), else None."""
        if self.speed.constant is None:
            return None
        if self._compiled is None:
            from etcsim.cpf.compiled import coordination, pack_coordination

            params = pack_coordination(self.speed.constant, self.k_c, self.mu, self.weights)
            self._compiled = CompiledDerivative(coordination, params)
        return self._compiled

    def derivative(self, t, z):
        """gamma' = v_d(gamma) + v_c; every estimate advances at v_d(gammahat)."""
        dz = np.zeros_like(z)
        dz[0] = self.speed(z[0]) + self.v_c(z)
        slots = self._estimator_slots()
        dz[slots] = self.speed(z[slots])
        return dz

    def next_tick(self, after):
        """Periodic broadcasts only."""
        return self._comm_tick(after)

    def on_tick(self, t, z) -> Reset:
        """Periodic broadcast."""
        return self._broadcast(z) if self._periodic_due(t) else Reset(z)

    def sample(self, t, z):
        """gamma, v_c and the estimation signals."""
        columns = {"gamma": z[0], "v_c": self.v_c(z)}
        columns.update(self._etc_columns(t, z))
        return {self.agent: columns}


class CpfCoordinationNetwork(PassiveDefaults):
    """Continuous communication (Theorem 3.1): gamma' = v_d(gamma) - K tanh(mu L z(gamma))."""

    triggers = ()

    def __init__(self, gamma0, adjacency, speed, k_c, mu) -> None:
        self.agent, self.z0 = 0, np.array(gamma0, dtype=float)
        self.speed, self.k_c, self.mu = speed, k_c, mu
        self.laplacian = np.diag(adjacency.sum(axis=1)) - adjacency

    def v_c(self, z):
        """(3.23) with true neighbour parameters."""
        return -self.k_c * np.tanh(self.mu * (self.laplacian @ self.speed.z(z)))

    def derivative(self, t, z):
        """The stacked closed loop."""
        return self.speed(z) + self.v_c(z)

    def on_trigger(self, t, z, name):  # pragma: no cover - no triggers
        raise AssertionError("continuous communication has no triggers")

    on_tick = on_message = on_trigger

    def sample(self, t, z):
        """gamma and v_c per agent."""
        vc = self.v_c(z)
        return {i: {"gamma": z[i], "v_c": vc[i]} for i in range(len(self.z0))}
