"""Chapter 1 rendezvous (Example 1.1): single integrators with a zero-order-hold estimator.

Agent i moves as x_i' = u_i in R^d (1.1). It keeps a replica xhat_i of what its out-neighbours
believe about it and a held copy xhat_ij of each in-neighbour j (1.3). Law (1.4):

    u_i = -k sum_j a_ij (x_i - xhat_ij),

with communication modes

* ``etc``: broadcast when ||x_i - xhat_i|| >= h(t) (1.5), then reset xhat_i = x_i;
* ``periodic``: broadcast every ``period`` seconds with the same estimator;
* ``continuous``: law (1.2), u_i = -k sum_j a_ij (x_i - x_j), one network-wide ODE, no messages.

With the ZOH estimator every segment is linear time invariant, so the engine propagates it
exactly. Initial estimates equal the true initial positions (spec 02 §4.1: the t0 broadcast is
assumed, not simulated or counted).
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np

from etcsim.analysis.figures import plot_raster, plot_series, plot_trajectories
from etcsim.analysis.metrics import disagreement, signal_matrix, xi_norm
from etcsim.config import config, param
from etcsim.engine.behaviour import LtiDynamics, Outgoing, Reset, Trigger, next_multiple
from etcsim.engine.topology import Topology
from etcsim.triggers import ConstantThreshold, Threshold, state_error

__all__ = ["RENDEZVOUS", "RendezvousAgent", "RendezvousNetwork", "RendezvousParams"]

_DEFAULT_POSITIONS = ((-4.0, 4.0), (5.0, 3.0), (4.0, -5.0), (-3.0, -4.0))


@config
class RendezvousParams:
    """Section ``rendezvous:`` of a scenario (spec 02 §8.2)."""

    initial_positions: tuple[tuple[float, ...], ...] = param(
        _DEFAULT_POSITIONS, doc="initial position of each agent, one row per agent"
    )
    gain: float = param(1.0, doc="gain k of law (1.4)", gt=0.0)
    communication: Literal["etc", "periodic", "continuous"] = param(
        "etc", doc="event-triggered, periodic or continuous communication"
    )
    period: float = param(0.1, doc="broadcast period of periodic communication, in s", gt=0.0)
    threshold: Threshold = param(
        default_factory=lambda: ConstantThreshold(value=0.5), doc="trigger threshold h(t)"
    )

    def check(self) -> list[tuple[str, str]]:
        """Cross-field checks: every position has the same dimension."""
        dims = {len(p) for p in self.initial_positions}
        if len(dims) != 1 or 0 in dims:
            return [("initial_positions", f"expected rows of one positive length, found {dims}")]
        return []


class RendezvousAgent:
    """One agent of the distributed rendezvous, with layout z = [x, xhat, xhat_ij..., u_held].

    ``u_held`` is present only with sampled monitoring and ``zoh_control``: then x' = u_held and
    the law is re-evaluated at each sampling instant.
    """

    def __init__(self, agent, positions, senders, weights, params, monitoring) -> None:
        self.agent = agent
        x0 = positions[agent]
        self.params = params
        self.d = d = len(x0)
        self.senders = list(senders)  # every possible in-neighbour over the run
        self._slot = {j: 2 + k for k, j in enumerate(self.senders)}
        self.zoh = monitoring.mode == "sampled" and monitoring.zoh_control
        self.Ts = monitoring.Ts
        n_blocks = 2 + len(self.senders) + (1 if self.zoh else 0)
        z0 = np.zeros(n_blocks * d)
        z0[: 2 * d] = np.tile(x0, 2)
        for j, slot in self._slot.items():
            z0[slot * d : (slot + 1) * d] = positions[j]
        self.z0 = z0
        self._set_weights(weights)
        self.threshold = params.threshold
        self.triggers = ()
        if params.communication == "etc":
            mode = monitoring.mode
            period = monitoring.Ts if mode == "sampled" else None
            self.triggers = (Trigger("state_error", self._g, mode=mode, period=period),)

    def _block(self, k: int) -> slice:
        return slice(k * self.d, (k + 1) * self.d)

    def _g(self, t, z):
        return state_error(z[self._block(0)], z[self._block(1)], self.threshold(t))

    def _set_weights(self, weights: np.ndarray) -> None:
        """Rebuild the segment dynamics for in-weights a_ij, j in `senders`."""
        self.weights = np.asarray(weights, dtype=float)
        d, n = self.d, self.z0.size
        m = np.zeros((n, n))
        eye = np.eye(d)
        if self.zoh:
            m[self._block(0), self._block(2 + len(self.senders))] = eye
        else:
            k = self.params.gain
            m[self._block(0), self._block(0)] = -k * self.weights.sum() * eye
            for j, a in zip(self.senders, self.weights, strict=True):
                m[self._block(0), self._block(self._slot[j])] = k * a * eye
        self._lti = LtiDynamics(m, np.zeros(n))

    def control(self, z: np.ndarray) -> np.ndarray:
        """Law (1.4) evaluated on the current estimates; z of shape (n,) or (n, k)."""
        x = z[self._block(0)]
        u = np.zeros_like(x)
        for j, a in zip(self.senders, self.weights, strict=True):
            u -= self.params.gain * a * (x - z[self._block(self._slot[j])])
        return u

    def lti(self) -> LtiDynamics:
        """Segment dynamics: always linear time invariant."""
        return self._lti

    def derivative(self, t: float, z: np.ndarray) -> np.ndarray:
        """dz/dt of the current segment."""
        return self._lti.matrix @ z

    def next_tick(self, after: float) -> float:
        """Periodic broadcasts, or the ZOH control update instants."""
        ticks = [math.inf]
        if self.params.communication == "periodic":
            ticks.append(next_multiple(after, self.params.period))
        if self.zoh:
            ticks.append(next_multiple(after, self.Ts))
        return min(ticks)

    def _broadcast(self, t: float, z: np.ndarray) -> Reset:
        z = z.copy()
        z[self._block(1)] = z[self._block(0)]
        x = z[self._block(0)].copy()
        return Reset(z, (Outgoing("state", x, 64 * self.d),))

    def on_trigger(self, t: float, z: np.ndarray, name: str) -> Reset:
        """Trigger (1.5) fired: broadcast x_i and reset the replica."""
        return self._broadcast(t, z)

    def on_tick(self, t: float, z: np.ndarray) -> Reset:
        """Periodic broadcast and/or ZOH control update."""
        reset = Reset(z)
        if self.params.communication == "periodic" and _on_grid(t, self.params.period):
            reset = self._broadcast(t, z)
        if self.zoh and _on_grid(t, self.Ts):
            z = reset.z.copy()
            z[self._block(2 + len(self.senders))] = self.control(z)
            reset = Reset(z, reset.outbox)
        return reset

    def on_message(self, t: float, z: np.ndarray, msg) -> Reset:
        """(1.3): hold the received position of sender j."""
        z = z.copy()
        z[self._block(self._slot[msg.src])] = msg.payload
        return Reset(z)

    def on_topology(self, t: float, z: np.ndarray, adjacency: np.ndarray) -> Reset:
        """New in-weights from row `agent` of the adjacency matrix."""
        self._set_weights(adjacency[self.agent, self.senders])
        return Reset(z)

    def sample(self, t, z):
        """Position, replica, control, ||e_i|| and h_i on the output grid."""
        x, x_hat = z[self._block(0)], z[self._block(1)]
        u = z[self._block(2 + len(self.senders))] if self.zoh else self.control(z)
        columns = {"x": x.T, "xhat": x_hat.T, "u": u.T, "e_norm": np.linalg.norm(x - x_hat, axis=0)}
        if self.params.communication == "etc":
            columns["h"] = self.threshold(t)
        return {self.agent: columns}

    def position(self, z: np.ndarray) -> np.ndarray:
        """The agent's position x_i."""
        return z[self._block(0)]


def _on_grid(t: float, period: float) -> bool:
    return abs(t / period - round(t / period)) < 1e-6


class RendezvousNetwork:
    """Continuous communication, law (1.2): the whole network as one ODE, x' = -k (L ⊗ I) x."""

    triggers = ()

    def __init__(self, x0: np.ndarray, adjacency: np.ndarray, gain: float) -> None:
        self.agent = 0
        self.n, self.d = x0.shape
        self.z0 = x0.reshape(-1).astype(float)
        self.gain = gain
        self.on_topology(0.0, self.z0, adjacency)

    def on_topology(self, t, z, adjacency) -> Reset:
        """New Laplacian."""
        lap = np.diag(adjacency.sum(axis=1)) - adjacency
        m = -self.gain * np.kron(lap, np.eye(self.d))
        self._lti = LtiDynamics(m, np.zeros(self.z0.size))
        return Reset(z)

    def lti(self) -> LtiDynamics:
        """Linear time-invariant network dynamics."""
        return self._lti

    def derivative(self, t, z):
        """dz/dt = -k (L ⊗ I) z."""
        return self._lti.matrix @ z

    def next_tick(self, after: float) -> float:
        """No ticks."""
        return math.inf

    def on_trigger(self, t, z, name):  # pragma: no cover - no triggers
        raise AssertionError("continuous rendezvous has no triggers")

    on_tick = on_message = on_trigger

    def sample(self, t, z):
        """Per-agent position and control."""
        x = z.reshape(self.n, self.d, -1)
        u = (self._lti.matrix @ z).reshape(self.n, self.d, -1)
        return {i: {"x": x[i].T, "u": u[i].T} for i in range(self.n)}

    def position(self, z):
        """Not a vehicle."""
        return None


class _Rendezvous:
    """The ``rendezvous`` mechanism (see `etcsim.models`)."""

    Params = RendezvousParams

    def check(self, scenario) -> list[tuple[str, str]]:
        """The graph is strongly connected and matches the number of agents."""
        p = scenario.params
        n = len(p.initial_positions)
        graphs = [("graph", scenario.graph)] + [
            (f"topology_events.{k}.graph", ev.graph)
            for k, ev in enumerate(scenario.topology_events)
        ]
        for key, spec in graphs:
            topo = Topology.from_spec(spec)
            if topo.n != n:
                return [
                    (key, f"expected {n} agents (rendezvous.initial_positions), found {topo.n}")
                ]
            if not topo.is_strongly_connected():
                return [
                    (
                        key,
                        "expected a strongly connected graph (rendezvous needs it), "
                        "found a disconnected one",
                    )
                ]
        return []

    def behaviours(self, scenario, topology, topologies, seeds):
        """One agent per node, or one network ODE with continuous communication."""
        p = scenario.params
        x0 = np.array(p.initial_positions, dtype=float)
        if p.communication == "continuous":
            return [RendezvousNetwork(x0, topology.adjacency, p.gain)]
        union = sum(t.adjacency > 0 for t in topologies)
        out = []
        for i in range(topology.n):
            senders = np.flatnonzero(union[i])
            weights = topology.adjacency[i, senders]
            out.append(RendezvousAgent(i, x0, senders, weights, p, scenario.monitoring))
        return out

    def metrics(self, scenario, topology, events, signals) -> dict:
        """disagreement_final (V of spec 02 §7), xi_norm_final and the error confinement."""
        t, x = signal_matrix(signals, "x", topology.n)
        v = disagreement(x, topology)
        xi = xi_norm(x, topology)
        tail = t >= 0.5 * scenario.horizon
        out = {
            "disagreement_final": float(v[-1]),
            "xi_norm_final": float(xi[-1]),
            "xi_norm_max_second_half": float(xi[tail].max()),
        }
        if "h" in signals.column_names:
            e = signals.column("e_norm").to_numpy()
            h = signals.column("h").to_numpy()
            out["error_excess_max"] = float(np.max(e - h))
        return out

    def figures(self, scenario, topology, events, signals, folder):
        """Trajectories, broadcast raster (Fig. 1.8b) and V(t) (Fig. 1.8a)."""
        t, x = signal_matrix(signals, "x", topology.n)
        return [
            plot_trajectories(x, folder / "trajectories.png", "Rendezvous trajectories"),
            plot_raster(events, topology.n, scenario.horizon, folder / "broadcasts.png"),
            plot_series(
                t,
                {"V(t)": disagreement(x, topology), "||xi(t)||": xi_norm(x, topology)},
                folder / "disagreement.png",
                "Disagreement",
                log=True,
            ),
        ]


RENDEZVOUS = _Rendezvous()
