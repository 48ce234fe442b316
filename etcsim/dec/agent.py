"""The ``dec`` and ``dec_coordination`` behaviours: trackers that localise and pursue a target.

`DecTracker` (spec 06 §3-§5, §7) is one tracker: its continuous state is

    z = [p, psi, gamma, e_gamma, q-hat]                    (2-D, 7 entries),
    z = [p, R (row-major), gamma, e_gamma, q-hat]          (3-D, 17 entries),

integrated with the control law evaluated inside the right-hand side (spec 06 §3.4(1)); q-hat
is the control-layer estimate extrapolated at the held velocity v-hat (§3.4(5)). The DEKF's
matrices and the neighbours' path-parameter copies are attributes changed only in hooks
(behaviour rule 11). The attitude R is re-orthonormalised at every hook.

The epoch timeline (spec 06 §7): at t_k = k T_s (the first through the start hook) the
tracker samples its range, corrects locally (6.40) and broadcasts the corrected pair (6.41); at
the fusion deadline t_k + tau_f (a late tick: after every delivery of its instant) it fuses the
pairs stamped k that arrived, the pi weights renormalised over them (6.42), resets q-hat and
v-hat to the fused estimate and predicts to t_k+1 in M sub-steps (6.43). A pair stamped with an
epoch already fused arrives late and is dropped (counted).

Coordination (spec 06 §4, §6.2): v_c = -k_c sum_j (gamma - g_j(t)) (6.44)/(6.70) over copies
g_j(t) = gamma_j(t_n) + rate_j (t - t_n) of the last message from each in-neighbour j; the rate
is the sender's gamma'(t_n) under periodic messages (spec 06 §4), bar-omega under
event-triggered ones (6.74). A reception makes v_c jump; e_gamma absorbs the jump so that
gamma' stays continuous (§3.4(3)). Event-triggered senders broadcast when
|gamma - gamma-hat| reaches h(t) (6.75), gamma-hat = gamma(t_n) + bar-omega (t - t_n) (6.73).

`CoordinationTracker` and `DecCoordinationNetwork` are the ideal-tracking model (e = 0, so the Type
I path speed gamma' = bar-omega + v_c): per-tracker agents with their copies in z (every
segment linear), and the oracle network of continuous communication, gamma' = bar-omega 1 -
k_c L gamma (spec 06 §8 S3).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from etcsim.dec.dekf import DekfNode, DekfSettings
from etcsim.dec.kinematics import reorthonormalise
from etcsim.dec.st_curves import StCurve
from etcsim.engine.behaviour import (
    LtiDynamics,
    Outgoing,
    PassiveDefaults,
    Reset,
    TickGrid,
    Trigger,
)
from etcsim.errors import FilterDivergence
from etcsim.estimation.gaussian import Estimate, Information
from etcsim.estimation.trajectories import Trajectory

__all__ = [
    "DecCoordinationNetwork",
    "CoordinationTracker",
    "Coordination",
    "DecTracker",
    "TrackingLaw",
    "pack_information",
    "unpack_information",
]


@dataclass(frozen=True)
class TrackingLaw:
    """The tracking controller of one tracker (spec 06 §3).

    Attributes
    ----------
    curve : StCurve
        r(gamma) (6.14)-(6.17).
    omega_bar : float
        Nominal path speed bar-omega, rad/s.
    epsilon : ndarray, shape (d,)
        Look-ahead vector, epsilon_1 != 0.
    delta_bar : ndarray, shape (m, d)
        Right inverse of Delta(epsilon) (spec 06 §3.2).
    k_p : ndarray, shape (d, d)
        K_p, positive definite.
    k_gamma : float
        k_gamma of Type II.
    law : {"I", "II"}
        Type I (gamma' = omega_d) or Type II ((6.28), (6.49)).
    bounds : ndarray, shape (m, 2), optional
        Componentwise input bounds [lo, hi] (spec 06 §1.1); None: no saturation.
    """

    curve: StCurve
    omega_bar: float
    epsilon: np.ndarray
    delta_bar: np.ndarray
    k_p: np.ndarray
    k_gamma: float
    law: str
    bounds: np.ndarray | None
    # The same constants as nested lists of floats, for the scalar fast path of `loop`.
    eps: list = field(init=False, repr=False)
    kp: list = field(init=False, repr=False)
    db: list = field(init=False, repr=False)
    box: list = field(init=False, repr=False)

    def __post_init__(self) -> None:
        lists = {
            "eps": self.epsilon,
            "kp": self.k_p,
            "db": self.delta_bar,
            "box": self.bounds if self.bounds is not None else [],
        }
        for name, value in lists.items():
            object.__setattr__(self, name, np.asarray(value, dtype=float).tolist())


@dataclass(frozen=True)
class Coordination:
    """How a tracker learns its in-neighbours' path parameters (spec 06 §4, §6.2).

    Attributes
    ----------
    mode : {"none", "periodic", "etc"}
        No coordination (v_c = 0), periodic ``coord`` messages, or event-triggered ones.
    k_c : float
        Consensus gain of (6.44)/(6.70).
    period : float
        T_c of periodic messages, s.
    threshold : callable or None
        h(t) of (6.75) (mode etc).
    compensation : bool
        Extrapolate a received gamma from its time stamp (spec 06 §6.2) or from the reception.
    monitoring : MonitoringSpec
        Exact or sampled monitoring of the trigger (6.75).
    """

    mode: str
    k_c: float
    period: float
    threshold: object | None
    compensation: bool
    monitoring: object


def pack_information(epoch: int, pair: Information) -> np.ndarray:
    """The payload of a ``dekf`` message: [k, z-tilde, upper triangle of Omega-tilde]."""
    rows, cols = np.triu_indices(pair.vector.size)
    return np.concatenate([[float(epoch)], pair.vector, pair.matrix[rows, cols]])


def unpack_information(payload: np.ndarray, n: int, period: float) -> tuple[int, Information]:
    """(k, the pair at t_k) of a ``dekf`` payload of a state of size `n`."""
    epoch = int(round(payload[0]))
    matrix = np.zeros((n, n))
    rows, cols = np.triu_indices(n)
    matrix[rows, cols] = payload[1 + n :]
    matrix[cols, rows] = payload[1 + n :]
    return epoch, Information(epoch * period, payload[1 : 1 + n], matrix)


class _Loop(NamedTuple):
    """The closed loop of one tracker at one instant, in plain floats (`DecTracker.loop`)."""

    rows: tuple
    u: list[float]
    v_c: float
    gamma_dot: float
    e_gamma_dot: float
    q_hat: list[float]
    v_hat: list[float]


class _Copies:
    """The copies g_j(t) = value_j + rate_j (t - t_j) of the in-neighbours' path parameters."""

    def _setup_copies(self, neighbours, gamma0: float, coordination: Coordination) -> None:
        self.neighbours = [int(j) for j in neighbours]
        self.coordination = coordination
        k = len(self.neighbours)
        # Until a first message, each copy is the tracker's own gamma(0): v_c(0) = 0.
        self._value = np.full(k, float(gamma0))
        self._rate = np.zeros(k)
        self._stamp = np.zeros(k)
        self._applied = np.full(k, -math.inf)
        self._slot = {j: s for s, j in enumerate(self.neighbours)}
        self._resum()
        self._coord_grid = (
            TickGrid(coordination.period) if coordination.mode == "periodic" else None
        )
        # The sender's broadcast estimator gamma-hat (6.73): its last broadcast, reset by each.
        self._sent_at, self._sent_gamma = 0.0, float(gamma0)
        self.triggers = ()
        if coordination.mode == "etc":
            self.triggers = (
                Trigger.monitored(
                    "gamma_error",
                    self._gamma_error,
                    coordination.monitoring,
                    coordination.threshold,
                ),
            )

    def correction_speed(self, t: float, gamma: float) -> float:
        """v_c = -k_c sum_j (gamma - g_j(t)) ((6.44), (6.70)) at one instant."""
        if not self.neighbours:
            return 0.0
        # sum_j g_j(t) = sum value_j + t sum rate_j - sum rate_j t_j
        values, rates, stamped = self._sums
        total = values + rates * t - stamped
        return -self.coordination.k_c * (len(self.neighbours) * gamma - total)

    def _resum(self) -> None:
        self._sums = (
            float(self._value.sum()),
            float(self._rate.sum()),
            float(self._rate @ self._stamp),
        )

    def _copy_rate(self, rate: float) -> float:
        return rate if self.coordination.mode == "periodic" else self.omega_bar

    def _receive_gamma(self, t: float, msg) -> bool:
        """Update the copy of the sender's gamma; False when the message is not newer."""
        slot = self._slot[msg.src]
        if not msg.t_sent > self._applied[slot]:
            return False
        self._applied[slot] = msg.t_sent
        stamp = msg.t_sent if self.coordination.compensation else t
        self._value[slot], self._stamp[slot] = float(msg.payload[0]), stamp
        self._rate[slot] = self._copy_rate(float(msg.payload[1]))
        self._resum()
        return True

    def _coord_tick(self, after: float) -> float:
        return self._coord_grid.next(after) if self._coord_grid is not None else math.inf

    def gamma_tilde(self, t, gamma):
        """gamma-tilde = gamma - gamma-hat(t) (6.72), gamma-hat = gamma(t_n) + bar-omega (t - t_n)
        the sender's broadcast estimator (6.73)."""
        return gamma - (
            self._sent_gamma + self.omega_bar * (np.asarray(t, dtype=float) - self._sent_at)
        )

    def _gamma_error(self, t, z):
        """The trigger (6.75): |gamma-tilde| - h(t)."""
        return np.abs(self.gamma_tilde(t, z[self._gamma])) - self.coordination.threshold(t)

    def _tilde_record(self, t: float, z: np.ndarray) -> dict[str, float]:
        tilde = float(self.gamma_tilde(t, z[self._gamma]))
        return {
            "gamma_tilde": tilde,
            "gamma_err": abs(tilde),
            "h": float(self.coordination.threshold(t)),
        }

    def _tilde_columns(self, t, z) -> dict[str, np.ndarray]:
        """gamma-tilde, |gamma-tilde| and h on the output grid (event-triggered coordination)."""
        tilde = self.gamma_tilde(t, z[self._gamma])
        h = np.broadcast_to(self.coordination.threshold(t), np.shape(t))
        return {"gamma_tilde": tilde, "gamma_err": np.abs(tilde), "h": h}


class DecTracker(_Copies, PassiveDefaults):
    """One tracker of spec 06: S-T curve tracking, coordination and its DEKF node.

    Parameters
    ----------
    agent : int
        0-based id.
    law : TrackingLaw
    coordination : Coordination
    dekf : DekfSettings
    neighbours : array_like of int
        In-neighbours (0-based), whose ``dekf`` and ``coord`` messages it fuses.
    send : bool
        Whether the tracker has out-neighbours (a lone tracker sends nothing).
    pose : tuple of (p0, attitude)
        p(0) and psi(0) (2-D) or R(0) (3-D).
    gamma0 : float
        gamma(0); gamma'(0) = 0 (spec 06 §3.4(4)).
    prior : Estimate
        x-hat_0|-1, P_0|-1.
    target : Trajectory
        The true target q(t).
    oracle : ndarray or None
        None: the controller uses the DEKF's estimate; else the bias b of q-hat = q + b,
        v-hat = v fed from the truth (spec 06 §10.1 D1, D2, D5).
    rng : numpy.random.Generator
        The range sensor's stream.
    """

    def __init__(
        self,
        agent: int,
        law: TrackingLaw,
        coordination: Coordination,
        dekf: DekfSettings,
        neighbours,
        send: bool,
        pose,
        gamma0: float,
        prior: Estimate,
        target: Trajectory,
        oracle: np.ndarray | None,
        rng: np.random.Generator,
    ) -> None:
        self.agent, self.law, self.dekf = agent, law, dekf
        self.omega_bar = law.omega_bar
        self._setup_copies(neighbours, gamma0, coordination)
        self.send, self.target, self.oracle, self.rng = send, target, oracle, rng
        d = self.dim = law.curve.dim
        self._dot = _dot2 if d == 2 else _dot3
        self.n = 2 * d
        att = 1 if d == 2 else 9
        self._gamma, self._e_gamma = d + att, d + att + 1
        self._q_hat = slice(d + att + 2, d + att + 2 + d)
        p0, attitude = pose
        a0 = [attitude] if d == 2 else np.asarray(attitude, dtype=float).ravel()
        z0 = np.concatenate([p0, a0, [gamma0, 0.0], prior.mean[:d]])
        self._v_hat = prior.mean[d:].tolist()
        # gamma'(0) = 0: e_gamma(0) = -omega_d(0) (Type II); Type I has e_gamma = 0.
        if law.law == "II":
            z0[self._e_gamma] = -(self.omega_bar + self.correction_speed(0.0, gamma0))
        self.z0 = z0
        self.node = DekfNode(agent, neighbours, prior, dekf, d)
        self.ticks = TickGrid(dekf.period)
        self.late_ticks = TickGrid(dekf.period, offset=dekf.fusion_delay)

    # --- the closed loop ----------------------------------------------------------------------

    def _frame(self, zl: list[float]) -> tuple[tuple, tuple]:
        """(rows of R, rows of R^T) from the state as a list: from psi in 2-D, read in 3-D."""
        if self.dim == 2:
            c, s = math.cos(zl[2]), math.sin(zl[2])
            return ((c, -s), (s, c)), ((c, s), (-s, c))
        return (zl[3:6], zl[6:9], zl[9:12]), (zl[3:12:3], zl[4:12:3], zl[5:12:3])

    def _target(self, t: float, zl: list[float]) -> tuple[list[float], list[float]]:
        """(q-hat, v-hat) the controller uses at t."""
        if self.oracle is None:
            return zl[self._q_hat], self._v_hat
        q = (self.target.position(t) + self.oracle).tolist()
        return q, self.target.velocity(t).tolist()

    def loop(self, t: float, z: np.ndarray) -> tuple:
        """The closed loop at one instant (spec 06 §3), in plain floats: the fast path of the
        right-hand side, which the solver calls thousands of times per segment. The fields of
        `_Loop`, as a plain tuple.

        u = Delta-bar (R^T (r'(gamma) omega_d + v-hat) - K_p e_p-hat) (6.50), saturated
        componentwise; Type II: e_gamma' = -k_gamma e_gamma + e_p-hat^T R^T r'(gamma) (6.61),
        gamma' = omega_d + e_gamma; Type I: gamma' = omega_d, e_gamma' = 0.
        """
        # NOTE: inlined in plain floats, not written with numpy formulas, for performance
        # reasons: the solver calls it at every stage of every step, and tools/bench/dec.py
        # holds S2D-3, S3D-3, E2D-3 and E3D-3 to their wall-time goals. tests/dec/test_pinned.py
        # pins it to the plain formulas of tests/dec/reference.py to 1e-12.
        law, dot = self.law, self._dot
        zl = z.tolist()
        rows, cols = self._frame(zl)
        gamma, e_gamma = zl[self._gamma], zl[self._e_gamma]
        q_hat, v_hat = self._target(t, zl)
        v_c = self.correction_speed(t, gamma)
        omega_d = self.omega_bar + v_c
        r, dr = law.curve.frame(gamma)
        a = list(map(_sub3, zl, r, q_hat))
        w = [x * omega_d + v for x, v in zip(dr, v_hat, strict=True)]
        e_p = [dot(col, a) - e for col, e in zip(cols, law.eps, strict=True)]
        feed = [dot(col, w) - dot(k, e_p) for col, k in zip(cols, law.kp, strict=True)]
        u = [dot(row, feed) for row in law.db]
        if law.bounds is not None:
            u = [min(max(ui, lo), hi) for ui, (lo, hi) in zip(u, law.box, strict=True)]
        if law.law == "II":
            b = dot(e_p, [dot(col, dr) for col in cols])
            gamma_dot, e_gamma_dot = omega_d + e_gamma, -law.k_gamma * e_gamma + b
        else:
            gamma_dot, e_gamma_dot = omega_d, 0.0
        return rows, u, v_c, gamma_dot, e_gamma_dot, q_hat, v_hat

    def derivative(self, t, z):
        """p' = R [v1, 0, 0]^T, R' = R S(omega) (or psi' = omega_3), gamma', e_gamma', q-hat'."""
        rows, u, _, gamma_dot, e_gamma_dot, _, v_hat = self.loop(t, z)
        rate = [row[0] * u[0] for row in rows]
        if self.dim == 2:
            rate.append(u[1])
        else:
            w1, w2, w3 = u[1:]
            for a, b, c in rows:  # (R S(omega))_i = (b w3 - c w2, c w1 - a w3, a w2 - b w1)
                rate += (b * w3 - c * w2, c * w1 - a * w3, a * w2 - b * w1)
        rate += (gamma_dot, e_gamma_dot, *v_hat)
        return np.array(rate)

    # --- hooks ----------------------------------------------------------------------------------

    def next_tick(self, after: float) -> float:
        """Range epochs and periodic coordination messages."""
        return min(self.ticks.next(after), self._coord_tick(after))

    def on_start(self, t0: float, z: np.ndarray) -> Reset:
        """Epoch 0 (spec 06 §5.2 step 0-2) and the first gamma broadcast (A8)."""
        record, outbox = self._correct(t0, z)
        if self.coordination.mode != "none":
            outbox = outbox + (self._gamma_message(t0, z),)
        return Reset(z, outbox, record)

    def on_tick(self, t: float, z: np.ndarray) -> Reset:
        """A range epoch (correct and send) and/or a periodic coordination message."""
        z = self._tidy(z)
        record, outbox = None, ()
        if self.ticks.contains(t):
            record, outbox = self._correct(t, z)
        if self._coord_grid is not None and self._coord_grid.contains(t):
            outbox = outbox + (self._gamma_message(t, z),)
        return Reset(z, outbox, record)

    def on_late_tick(self, t: float, z: np.ndarray) -> Reset:
        """The fusion deadline of epoch k: fuse (6.42), reset the control estimate, predict."""
        z = self._tidy(z)
        dekf = self.dekf
        k = int(round((t - dekf.fusion_delay) / dekf.period))
        try:
            estimate, others = self.node.fuse(k)
        except ValueError as exc:
            raise FilterDivergence(self.agent + 1, t, f"dekf epoch {k}", str(exc)) from None
        d = self.dim
        x_hat, cov = estimate.mean, estimate.cov
        z = z.copy()
        z[self._q_hat] = x_hat[:d] + (t - k * dekf.period) * x_hat[d:]
        self._v_hat = x_hat[d:].tolist()
        truth = np.concatenate(
            [self.target.position(k * dekf.period), self.target.velocity(k * dekf.period)]
        )
        record = {
            "epoch": float(k),
            "fused": float(1 + others),
            "x_hat": x_hat,
            "xtilde": float(np.linalg.norm(x_hat - truth)),
            "pos_sd_max": float(np.sqrt(np.linalg.eigvalsh(cov[:d, :d])[-1])),
            "P": cov.ravel(),
        }
        return Reset(z, (), record)

    def on_message(self, t: float, z: np.ndarray, msg) -> Reset:
        """A ``dekf`` pair kept for its epoch's fusion, or a ``coord`` copy update."""
        z = self._tidy(z)
        if msg.kind == "dekf":
            k, pair = unpack_information(msg.payload, self.n, self.dekf.period)
            self.node.receive(msg.src, k, pair)
            return Reset(z)
        before = self.correction_speed(t, z[self._gamma])
        if self._receive_gamma(t, msg) and self.law.law == "II":
            z = z.copy()
            z[self._e_gamma] -= self.correction_speed(t, z[self._gamma]) - before
        return Reset(z)

    def refresh(self, t: float, z: np.ndarray, kind: str) -> Reset | None:
        """A queued ``coord`` goes on the air now (``channel.queue.refresh: transmit``): gamma
        of now, gamma-hat reset to it. A ``dekf`` pair keeps its epoch (None)."""
        return Reset(z, (self._gamma_message(t, z),)) if kind == "coord" else None

    def on_trigger(self, t: float, z: np.ndarray, name: str) -> Reset:
        """(6.75): broadcast gamma and reset gamma-hat; records gamma-tilde, its size and h(t)
        just before the reset (the top of each saw-tooth)."""
        z = self._tidy(z)
        record = self._tilde_record(t, z)
        return Reset(z, (self._gamma_message(t, z),), record)

    # --- pieces -----------------------------------------------------------------------------

    def _tidy(self, z: np.ndarray) -> np.ndarray:
        """The state with its attitude re-orthonormalised (3-D, spec 06 §1.1)."""
        if self.dim == 2:
            return z
        z = z.copy()
        z[3:12] = reorthonormalise(z[3:12].reshape(3, 3)).ravel()
        return z

    def _correct(self, t: float, z: np.ndarray) -> tuple[dict, tuple[Outgoing, ...]]:
        """Spec 06 §5.2 steps 1-2 at epoch k: the range, the local correction (6.40), the send."""
        dekf, d = self.dekf, self.dim
        k = int(round(t / dekf.period))
        p = z[:d]
        q = self.target.position(t)
        diff = p - q
        y = float(np.sqrt(diff @ diff + dekf.depth_offset**2)) + dekf.range_std * float(
            self.rng.standard_normal()
        )
        try:
            pair, record = self.node.correct(k, y, p)
        except ValueError as exc:
            raise FilterDivergence(self.agent + 1, t, f"dekf epoch {k}", str(exc)) from None
        outbox = ()
        if self.send and pair is not None:
            payload = pack_information(k, pair)
            outbox = (Outgoing("dekf", payload, 64 * payload.size),)
        return record, outbox

    def _gamma_message(self, t: float, z: np.ndarray) -> Outgoing:
        gamma = float(z[self._gamma])
        rate = float(_Loop(*self.loop(t, z)).gamma_dot)
        self._sent_at, self._sent_gamma = t, gamma
        return Outgoing("coord", np.array([gamma, rate]), 128)

    # --- outputs ------------------------------------------------------------------------------

    def sample(self, t, z):
        """The signals of spec 06 §7 "Logging" on the output grid."""
        d = self.dim
        loops = [_Loop(*self.loop(tk, zk)) for tk, zk in zip(t.tolist(), z.T, strict=True)]
        u = np.array([lp.u for lp in loops])
        v_c = np.array([lp.v_c for lp in loops])
        gamma_dot = np.array([lp.gamma_dot for lp in loops])
        q_hat = np.array([lp.q_hat for lp in loops])
        v_hat = np.array([lp.v_hat for lp in loops])
        rows = np.array([lp.rows for lp in loops])  # (k, d, d): R per sample
        gamma = z[self._gamma]
        p = z[:d].T
        q, v = self.target.position(t), self.target.velocity(t)
        r = self.law.curve.position(gamma).T
        e_p = np.einsum("kji,kj->ki", rows, p - r - q) - self.law.epsilon
        e_gamma = gamma_dot - (self.omega_bar + v_c)
        e_p_hat = np.einsum("kji,kj->ki", rows, p - r - q_hat) - self.law.epsilon
        columns = {
            "p": p,
            "q": q,
            "v": v,
            "p_d": r + q,
            "p_d_hat": r + q_hat,
            "q_hat": q_hat,
            "v_hat": v_hat,
            "u": u,
            "e": np.sqrt(np.sum(e_p**2, axis=1) + e_gamma**2),
            "e_p": np.linalg.norm(e_p, axis=1),
            "e_p_hat": np.linalg.norm(e_p_hat, axis=1),
            "e_gamma": e_gamma,
            "xtilde": np.sqrt(np.sum((q_hat - q) ** 2 + (v_hat - v) ** 2, axis=1)),
            "qtilde": np.linalg.norm(q_hat - q, axis=1),
            "range": np.linalg.norm(p - q, axis=1),
            "gamma": gamma,
            "gamma_dot": gamma_dot,
            "v_c": v_c,
        }
        if d == 2:
            columns["psi"] = z[2]
        else:
            columns["R"] = z[3:12].T
        if self.coordination.mode == "etc":
            columns.update(self._tilde_columns(t, z))
        return {self.agent: columns}

    def position(self, z):
        """p, for distance-dependent channels."""
        return z[: self.dim]

    def report(self) -> dict:
        """DEKF pairs that arrived after their epoch's deadline, and pairs missing at one."""
        return {f"dekf_{name}": value for name, value in self.node.counts.items()}


def _dot2(x, y) -> float:
    """x . y of two 2-sequences of floats."""
    return x[0] * y[0] + x[1] * y[1]


def _dot3(x, y) -> float:
    """x . y of two 3-sequences of floats."""
    return x[0] * y[0] + x[1] * y[1] + x[2] * y[2]


def _sub3(p: float, r: float, q: float) -> float:
    return p - r - q


class CoordinationTracker(_Copies, PassiveDefaults):
    """Ideal tracking with coordination through the channel: z = [gamma, g_j (j in N_in)].

    gamma' = bar-omega + v_c (Type I with e = 0), each copy g_j' = rate_j: every segment is
    linear and propagated exactly, the trigger (6.75) located by root finding. The sender's
    gamma-hat follows in closed form from its last broadcast.
    """

    def __init__(self, agent: int, omega_bar: float, gamma0: float, neighbours, coordination):
        self.agent, self.omega_bar = agent, omega_bar
        self._setup_copies(neighbours, gamma0, coordination)
        self._gamma = 0
        self.z0 = np.concatenate([[gamma0], self._value])
        self._build()

    def _build(self) -> None:
        k = len(self.neighbours)
        m = np.zeros((k + 1, k + 1))
        m[0, 0] = -self.coordination.k_c * k
        m[0, 1:] = self.coordination.k_c
        self._lti = LtiDynamics(m, np.concatenate([[self.omega_bar], self._rate]))

    def lti(self) -> LtiDynamics:
        """gamma' = bar-omega - k_c sum_j (gamma - g_j), g_j' = rate_j."""
        return self._lti

    def derivative(self, t, z):
        """The linear segment's right-hand side."""
        return self._lti.matrix @ z + self._lti.offset

    def next_tick(self, after: float) -> float:
        """Periodic messages only."""
        return self._coord_tick(after)

    def _message(self, t, z) -> Outgoing:
        gamma = float(z[0])
        rate = float(self.derivative(t, z)[0])
        self._sent_at, self._sent_gamma = t, gamma
        return Outgoing("coord", np.array([gamma, rate]), 128)

    def on_start(self, t0, z) -> Reset:
        """The first broadcast at t = 0 (A8)."""
        return Reset(z, (self._message(t0, z),))

    def on_tick(self, t, z) -> Reset:
        """A periodic message."""
        return Reset(z, (self._message(t, z),))

    def refresh(self, t, z, kind) -> Reset:
        """The queued ``coord`` goes on the air now (``channel.queue.refresh: transmit``):
        gamma of now, gamma-hat reset to it."""
        return Reset(z, (self._message(t, z),))

    def on_trigger(self, t, z, name) -> Reset:
        """(6.75): broadcast and reset gamma-hat."""
        record = self._tilde_record(t, z)
        return Reset(z, (self._message(t, z),), record)

    def on_message(self, t, z, msg) -> Reset:
        """The copy of the sender: its value now, and its rate."""
        if not self._receive_gamma(t, msg):
            return Reset(z)
        slot = self._slot[msg.src]
        z = z.copy()
        z[1 + slot] = self._value[slot] + self._rate[slot] * (t - self._stamp[slot])
        self._build()
        return Reset(z)

    def sample(self, t, z):
        """gamma, gamma' and v_c (and the trigger's error and threshold)."""
        rate = self._lti.matrix[0] @ z + self.omega_bar
        columns = {"gamma": z[0], "gamma_dot": rate, "v_c": rate - self.omega_bar}
        if self.coordination.mode == "etc":
            columns.update(self._tilde_columns(t, z))
        return {self.agent: columns}


class DecCoordinationNetwork(PassiveDefaults):
    """Continuous (oracle) coordination, spec 06 §8 S3: gamma' = bar-omega 1 - k_c L gamma."""

    triggers = ()

    def __init__(self, gamma0, laplacian: np.ndarray, omega_bar: float, k_c: float) -> None:
        self.agent, self.z0 = 0, np.array(gamma0, dtype=float)
        self._lti = LtiDynamics(-k_c * laplacian, np.full(len(self.z0), omega_bar))

    def lti(self) -> LtiDynamics:
        """Linear and time invariant."""
        return self._lti

    def derivative(self, t, z):
        """The stacked closed loop."""
        return self._lti.matrix @ z + self._lti.offset

    def on_trigger(self, t, z, name):  # pragma: no cover - no triggers
        raise AssertionError("continuous coordination has no triggers")

    on_tick = on_message = on_trigger

    def sample(self, t, z):
        """gamma, gamma' and v_c per tracker."""
        rate = self._lti.matrix @ z + self._lti.offset[:, None]
        return {
            i: {"gamma": z[i], "gamma_dot": rate[i], "v_c": rate[i] - self._lti.offset[i]}
            for i in range(len(self.z0))
        }
