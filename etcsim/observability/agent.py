"""The ``ranging`` behaviours: one agent per tracker (or vehicle) carrying both filters of spec 04.

Spec 04 §7.5 as decided for etcsim: the target and the beacon are exogenous trajectories, not
agents, and one agent samples its own ranges every T_s from t = 0 (the first through the start
hook) and feeds the same samples to its EKF and its KF-LTV, so no sensor message crosses the
channel. Its motion is prescribed in closed form (spec 04 §2.2), so the agent has no
continuous state: z is empty and every segment is trivially exact. Between samples each
filter's estimate is held (the posterior of the last sample), which the signals show.

Noise comes from the run's seed tree, one stream per sensor: stream 0 the range, stream 1 the
tracker-position (target problem) or water-velocity (navigation) measurement. Every sample
draws from both streams, whatever the noise levels, so a level set to zero never shifts the
other stream.

A filter whose covariance stops being positive definite raises `FilterDivergence` naming the
agent, the instant and the filter.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from etcsim.engine.behaviour import LtiDynamics, PassiveDefaults, Reset, TickGrid
from etcsim.errors import FilterDivergence
from etcsim.estimation.gaussian import Estimate
from etcsim.estimation.kalman import KalmanFilter, Update
from etcsim.estimation.ranges import slant_range
from etcsim.estimation.trajectories import Trajectory
from etcsim.observability.filters import NavEKF, NavLTVKF, RangeEKF, RangeLTVKF

__all__ = ["FILTERS", "NavigationVehicle", "TargetTracker", "noise_factor"]

FILTERS = ("ekf", "kf_ltv")
"""The two filters every agent runs, in the order of the metric and column suffixes."""

_EMPTY = LtiDynamics(np.zeros((0, 0)), np.zeros(0))


def noise_factor(cov: np.ndarray) -> np.ndarray:
    """A square root L of a positive semidefinite covariance, L L^T = cov (zero allowed)."""
    w, v = np.linalg.eigh(np.asarray(cov, dtype=float))
    return v * np.sqrt(np.clip(w, 0.0, None))


@dataclass
class _Books:
    """What one filter did over the run (spec 04 §7.5: refusals counted)."""

    estimate: Estimate
    applied: int = 0
    late: int = 0
    degenerate: int = 0
    innovation_abs_max: float = 0.0

    def count(self, update: Update) -> None:
        if update.applied:
            self.applied += 1
            self.innovation_abs_max = max(
                self.innovation_abs_max, float(np.abs(update.innovation).max())
            )
        else:
            setattr(self, update.status, getattr(self, update.status) + 1)
        self.estimate = update.estimate


class _RangingAgent(PassiveDefaults):
    """Sampling every `period` from t = 0 and the books of both filters; no continuous state."""

    triggers = ()
    z0 = np.zeros(0)

    def _setup(self, agent: int, period: float, rngs, filters: dict[str, KalmanFilter]) -> None:
        self.agent = agent
        self.ticks = TickGrid(period)
        self.range_rng, self.aux_rng = rngs
        self.filters = filters

    def lti(self) -> LtiDynamics:
        """An empty state: every segment is exact."""
        return _EMPTY

    def derivative(self, t, z):
        """Nothing evolves continuously."""
        return z

    def next_tick(self, after: float) -> float:
        """The next sampling instant."""
        return self.ticks.next(after)

    def on_start(self, t0: float, z: np.ndarray) -> Reset:
        """The prior errors, then the first sample at t = 0."""
        record = self._errors(t0, "prior")
        record.update(self._sample_and_update(t0))
        return Reset(z, record=record)

    def on_tick(self, t: float, z: np.ndarray) -> Reset:
        """One sample, both filters updated."""
        return Reset(z, record=self._sample_and_update(t))

    def on_message(self, t, z, msg) -> Reset:
        """No messages are addressed to a ranging agent."""
        raise AssertionError(f"ranging agent {self.agent + 1} received a message at t={t}")

    def report(self) -> dict:
        """Per filter: applied, late (dropped) and degenerate updates, max |innovation|."""
        return {
            name: {
                "updates": b.applied,
                "dropped_late": b.late,
                "degenerate": b.degenerate,
                "innovation_abs_max": b.innovation_abs_max,
            }
            for name, b in self.books.items()
        }

    def _step(self, name: str, t: float, y, u=None) -> Update:
        """Predict filter `name` to `t` and update with `y`; a lost definiteness is an error."""
        books = self.books[name]
        try:
            update = self.filters[name].step(books.estimate, y, u)
        except ValueError as exc:
            raise FilterDivergence(self.agent + 1, t, name, str(exc)) from None
        books.count(update)
        return update

    def _held(self, t: np.ndarray) -> dict[str, np.ndarray]:
        """Each filter's held estimate and covariance diagonal, on the times `t` (k,)."""
        k = np.size(t)
        out = {}
        for name, books in self.books.items():
            est = books.estimate
            for column, value in self._estimate_columns(name, est).items():
                out[column] = np.broadcast_to(value, (k, value.size))
            out[f"P_{name}"] = np.broadcast_to(np.diag(est.cov), (k, est.dim))
        return out


class TargetTracker(_RangingAgent):
    """Spec 04 §7.1-§7.3, §9.1: a tracker ranging to a target; EKF and KF-LTV on one model.

    Parameters
    ----------
    agent : int
        0-based id.
    tracker, target : Trajectory
        True motions p(t) and q(t).
    ekf : RangeEKF
    kf_ltv : RangeLTVKF
    prior : tuple of (x0, P0_ekf, P0_kf_ltv)
        The kinematic prior x0 = (q0[, v0[, a0]]) shared by both filters, and their P0.
    period : float
        Sample period T_s, s.
    range_std : float
        Range noise standard deviation, m.
    position_cov : ndarray, shape (n, n)
        Covariance of the tracker-position measurement p_m = p + n_p, m^2.
    rngs : pair of numpy.random.Generator
        Range and tracker-position streams.
    """

    def __init__(
        self,
        agent: int,
        tracker: Trajectory,
        target: Trajectory,
        ekf: RangeEKF,
        kf_ltv: RangeLTVKF,
        prior,
        period: float,
        range_std: float,
        position_cov: np.ndarray,
        rngs,
    ) -> None:
        self._setup(agent, period, rngs, {"ekf": ekf, "kf_ltv": kf_ltv})
        self.tracker, self.target = tracker, target
        self.range_std, self.position_factor = range_std, noise_factor(position_cov)
        x0, p0_ekf, p0_kf = prior
        self.books = {
            "ekf": _Books(ekf.prior(0.0, x0, p0_ekf)),
            "kf_ltv": _Books(kf_ltv.prior(x0, p0_kf)),
        }

    def _sample_and_update(self, t: float) -> dict:
        p = self.tracker.position(t)
        r_m = float(slant_range(p, self.target.position(t))) + self.range_std * float(
            self.range_rng.standard_normal()
        )
        p_m = p + self.position_factor @ self.aux_rng.standard_normal(p.size)
        record = {}
        for name, filt in self.filters.items():
            update = self._step(name, t, filt.measurement(t, r_m, p_m))
            if update.applied:
                record[f"innovation_{name}"] = float(update.innovation[0])
        record.update(self._errors(t, "post"))
        return record

    def _errors(self, t: float, which: str) -> dict:
        """Position and velocity error norms of both filters (which: prior or post)."""
        q, v = self.target.position(t), self.target.velocity(t)
        out = {}
        for name, filt in self.filters.items():
            est = self.books[name].estimate
            suffix = name if which == "post" else name + "_prior"
            out[f"pos_err_{suffix}"] = float(np.linalg.norm(filt.position(est) - q))
            v_hat = filt.velocity(est)
            if v_hat is not None:
                out[f"vel_err_{suffix}"] = float(np.linalg.norm(v_hat - v))
        return out

    def _estimate_columns(self, name: str, est: Estimate) -> dict[str, np.ndarray]:
        filt = self.filters[name]
        out = {f"q_{name}": filt.position(est)}
        v_hat = filt.velocity(est)
        if v_hat is not None:
            out[f"v_{name}"] = v_hat
        return out

    def sample(self, t, z):
        """True tracker and target, each filter's held estimate and covariance diagonal."""
        columns = {
            "p": self.tracker.position(t),
            "q": self.target.position(t),
            "v": self.target.velocity(t),
        }
        columns.update(self._held(t))
        return {self.agent: columns}


class NavigationVehicle(_RangingAgent):
    """Spec 04 §6, §7.2-§7.3, §9.2: a vehicle ranging to a known beacon, p' = u + v_c.

    Parameters
    ----------
    agent : int
        0-based id.
    beacon : ndarray, shape (n,)
        Beacon position s.
    displacement : Trajectory
        lambda(t) = int_0^t u (4.65); its velocity is the water-relative velocity u(t).
    start, current : ndarray, shape (n,)
        True p(0) and v_c, so p(t) = p(0) + lambda(t) + t v_c (4.64).
    ekf : NavEKF
    kf_ltv : NavLTVKF
    prior : tuple of (p0, vc0, P0_ekf, P0_kf_ltv)
    period : float
        Sample period T_s, s.
    range_std : float
        Range noise standard deviation, m.
    velocity_cov : ndarray, shape (n, n)
        Covariance of the measured water velocity u_m = u + n_u, (m/s)^2.
    exact_increments : bool
        Feed the exact Delta-lambda to the filters (RT-14) instead of the held u_m (§7.2).
    rngs : pair of numpy.random.Generator
        Range and velocity streams.
    """

    def __init__(
        self,
        agent: int,
        beacon: np.ndarray,
        displacement: Trajectory,
        start: np.ndarray,
        current: np.ndarray,
        ekf: NavEKF,
        kf_ltv: NavLTVKF,
        prior,
        period: float,
        range_std: float,
        velocity_cov: np.ndarray,
        exact_increments: bool,
        rngs,
    ) -> None:
        self._setup(agent, period, rngs, {"ekf": ekf, "kf_ltv": kf_ltv})
        self.beacon, self.displacement = np.asarray(beacon), displacement
        self.start, self.current = np.asarray(start), np.asarray(current)
        self.range_std, self.velocity_factor = range_std, noise_factor(velocity_cov)
        self.exact_increments = exact_increments
        p0, vc0, p0_ekf, p0_kf = prior
        self.books = {
            "ekf": _Books(ekf.prior(0.0, p0, vc0, p0_ekf)),
            "kf_ltv": _Books(kf_ltv.prior(p0, vc0, p0_kf)),
        }
        # lambda_k as the filters know it, and the input held since the last sample.
        self.lam = np.zeros(self.beacon.size)
        self.t_last, self.u_held = -math.inf, None

    def true_position(self, t):
        """p(t) = p(0) + lambda(t) + t v_c (4.64), shape (n,) or (k, n)."""
        t = np.asarray(t, dtype=float)
        return self.start + self.displacement.position(t) + t[..., None] * self.current

    def _sample_and_update(self, t: float) -> dict:
        r_m = float(slant_range(self.true_position(t), self.beacon)) + self.range_std * float(
            self.range_rng.standard_normal()
        )
        u_m = self.displacement.velocity(t) + self.velocity_factor @ self.aux_rng.standard_normal(
            self.beacon.size
        )
        increment = None
        if self.u_held is not None:
            if self.exact_increments:
                lam = self.displacement.position(t)
                increment, self.lam = lam - self.lam, lam
            else:
                increment = self.u_held
                self.lam = self.lam + (t - self.t_last) * self.u_held
        self.t_last, self.u_held = t, u_m
        ekf, kf = self.filters["ekf"], self.filters["kf_ltv"]
        record = {}
        for name, y in (
            ("ekf", ekf.measurement(t, r_m)),
            ("kf_ltv", kf.measurement(t, r_m, self.lam)),
        ):
            update = self._step(name, t, y, increment)
            if update.applied:
                record[f"innovation_{name}"] = float(update.innovation[0])
        record.update(self._errors(t, "post"))
        return record

    def _errors(self, t: float, which: str) -> dict:
        """Position and current error norms of both filters (which: prior or post)."""
        p = self.true_position(t)
        out = {}
        for name, filt in self.filters.items():
            est = self.books[name].estimate
            suffix = name if which == "post" else name + "_prior"
            out[f"pos_err_{suffix}"] = float(np.linalg.norm(filt.position(est) - p))
            out[f"current_err_{suffix}"] = float(np.linalg.norm(filt.current(est) - self.current))
        return out

    def _estimate_columns(self, name: str, est: Estimate) -> dict[str, np.ndarray]:
        filt = self.filters[name]
        return {f"p_{name}": filt.position(est), f"vc_{name}": filt.current(est)}

    def sample(self, t, z):
        """True position and current, each filter's held estimate and covariance diagonal."""
        k = np.size(t)
        columns = {
            "p": self.true_position(t),
            "vc": np.broadcast_to(self.current, (k, self.current.size)),
        }
        columns.update(self._held(t))
        return {self.agent: columns}
