"""One double-integrator agent with event-triggered broadcasts, as an etcsim behaviour.

Agent i has a position p_i and a velocity v_i in R^d (d = 1 or 2), x_i = (p_i, v_i):

    x_i' = A x_i + B u_i,   A = [[0, I], [0, 0]],   B = [[0], [I]]      (p_i'' = u_i)

under the second-order consensus law of Ren and Atkins (Int. J. Robust Nonlinear Control 17,
2007), evaluated on estimates:

    u_i = -K z_i,   z_i = sum_j a_ij (xhat_i - xhat_ij),   K = [k_p I, k_v I].

``xhat_i`` is the replica of agent i's last broadcast and ``xhat_ij`` its estimate of
in-neighbour j. Both follow the agent model without input, xhat' = A xhat: the last broadcast
state moves on as free motion, the model-based estimate of event-based broadcasting (Seyboth,
Dimarogonas and Johansson, Automatica 49, 2013). A state x_j sent at t_sent becomes
xhat_ij = Phi(t - t_sent) x_j with Phi(tau) = exp(A tau), so a receiver's estimate equals the
sender's replica under any delay. With ``etc`` communication agent i broadcasts x_i when

    ||xhat_i - x_i|| >= sigma ||z_i|| + eps,

the relative threshold of Tabuada (IEEE TAC 52, 2007) applied to the local disagreement, plus
an absolute part eps > 0: the error starts at 0 after a broadcast and grows at a bounded rate,
so the inter-event times are bounded away from zero. With ``periodic`` communication it
broadcasts every ``period`` seconds instead.

The local state is z = [x_i, xhat_i, xhat_ij for each possible sender j], each of 2d entries.
The law is linear in z, so every segment is dz/dt = M z and the engine propagates it exactly.
"""

from __future__ import annotations

import math

import numpy as np

from etcsim.engine import LtiDynamics, MonitoringSpec, Outgoing, Reset, TickGrid, Trigger

__all__ = ["DoubleIntegratorAgent", "free_motion"]


def free_motion(x: np.ndarray, tau: float) -> np.ndarray:
    """Phi(tau) x = (p + tau v, v): the double integrator without input over `tau` seconds.

    Parameters
    ----------
    x : ndarray, shape (2d,)
        Position then velocity.
    tau : float
        Elapsed time, in s.
    """
    d = len(x) // 2
    return np.concatenate([x[:d] + tau * x[d:], x[d:]])


class DoubleIntegratorAgent:
    """Agent i of the network (module docstring), a behaviour of ``etcsim.engine``.

    Parameters
    ----------
    agent : int
        0-based id.
    initial : ndarray, shape (N, 2d)
        Initial states (positions then velocities) of all agents; estimates start exact.
    senders : sequence of int
        0-based in-neighbours j.
    weights : ndarray, shape (len(senders),)
        In-weights a_ij.
    kp, kv : float
        Gains k_p and k_v of the law.
    communication : {"etc", "periodic"}
        Event-triggered or periodic broadcasts.
    sigma, eps : float
        Relative and absolute parts of the threshold (``etc``).
    period : float
        Broadcast period, in s (``periodic``).
    monitoring : MonitoringSpec
        Exact or sampled trigger monitoring.
    """

    def __init__(
        self,
        agent: int,
        initial: np.ndarray,
        senders,
        weights,
        *,
        kp: float,
        kv: float,
        communication: str,
        sigma: float,
        eps: float,
        period: float,
        monitoring: MonitoringSpec,
    ) -> None:
        self.agent = agent
        self.senders = [int(j) for j in senders]
        n = initial.shape[1]
        d = n // 2
        self.n, self.d = n, d
        self.sigma, self.eps = sigma, eps
        self._slot = {j: slice((2 + k) * n, (3 + k) * n) for k, j in enumerate(self.senders)}
        size = (2 + len(self.senders)) * n
        z0 = np.zeros(size)
        z0[:n] = z0[n : 2 * n] = initial[agent]
        for j, sl in self._slot.items():
            z0[sl] = initial[j]
        self.z0 = z0
        # z_i = D z: the weighted local disagreement of the estimates.
        eye = np.eye(n)
        self._disagreement = np.zeros((n, size))
        self._disagreement[:, n : 2 * n] = np.sum(weights) * eye
        for j, a in zip(self.senders, weights, strict=True):
            self._disagreement[:, self._slot[j]] = -a * eye
        gain = np.hstack([kp * np.eye(d), kv * np.eye(d)])
        self._law = -gain @ self._disagreement
        a_block = np.block([[np.zeros((d, d)), np.eye(d)], [np.zeros((d, d)), np.zeros((d, d))]])
        matrix = np.kron(np.eye(2 + len(self.senders)), a_block)
        matrix[d:n] += self._law  # B u_i enters the velocity rows of x_i
        self._lti = LtiDynamics(matrix, np.zeros(size))
        self._grid = TickGrid(period) if communication == "periodic" else None
        self.triggers = ()
        if communication == "etc":
            sampled = monitoring.mode == "sampled"
            self.triggers = (
                Trigger(
                    "relative",
                    self._g,
                    mode=monitoring.mode,
                    period=monitoring.Ts if sampled else None,
                    # eps is the threshold's floor: the invariant check is relative to it.
                    scale=lambda t: np.full(np.shape(t), eps),
                ),
            )

    def error(self, z: np.ndarray) -> np.ndarray:
        """||xhat_i - x_i||, shape () or (k,) for z of shape (n_z,) or (n_z, k)."""
        return np.linalg.norm(z[self.n : 2 * self.n] - z[: self.n], axis=0)

    def threshold(self, z: np.ndarray) -> np.ndarray:
        """sigma ||z_i|| + eps, shape () or (k,)."""
        return self.sigma * np.linalg.norm(self._disagreement @ z, axis=0) + self.eps

    def _g(self, t, z):
        return self.error(z) - self.threshold(z)

    def lti(self) -> LtiDynamics:
        """dz/dt = M z on every segment."""
        return self._lti

    def derivative(self, t: float, z: np.ndarray) -> np.ndarray:
        """dz/dt = M z (module docstring)."""
        return self._lti.matrix @ z

    def next_tick(self, after: float) -> float:
        """The next periodic broadcast; none under ``etc``."""
        return self._grid.next(after) if self._grid else math.inf

    def _broadcast(self, z: np.ndarray, record=None) -> Reset:
        z = z.copy()
        z[self.n : 2 * self.n] = z[: self.n]
        return Reset(z, (Outgoing("state", z[: self.n].copy(), 64 * self.n),), record)

    def on_trigger(self, t: float, z: np.ndarray, name: str) -> Reset:
        """The threshold is reached: broadcast x_i and reset the replica to it.

        The record keeps ||e_i|| and the threshold just before the reset.
        """
        record = {"e_norm": float(self.error(z)), "h": float(self.threshold(z))}
        return self._broadcast(z, record)

    def on_tick(self, t: float, z: np.ndarray) -> Reset:
        """A periodic broadcast."""
        return self._broadcast(z)

    def on_message(self, t: float, z: np.ndarray, msg) -> Reset:
        """xhat_ij = Phi(t - t_sent) x_j: the received state moved on over the delay."""
        z = z.copy()
        z[self._slot[msg.src]] = free_motion(msg.payload, t - msg.t_sent)
        return Reset(z)

    def sample(self, t, z):
        """x (positions, then velocities), xhat, u, ||e|| and the threshold on the grid."""
        return {
            self.agent: {
                "x": z[: self.n].T,
                "xhat": z[self.n : 2 * self.n].T,
                "u": (self._law @ z).T,
                "e_norm": self.error(z),
                "h": self.threshold(z),
            }
        }

    def position(self, z: np.ndarray) -> np.ndarray:
        """p_i, for distance-dependent delays."""
        return z[: self.d]
