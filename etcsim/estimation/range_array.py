"""Spec 05 §5.2: the centralised range-only EKF of one target, ranged by several trackers.

One filter per target is exactly the centralised EKF, since the joint model is block diagonal
(spec 05 §5.2 RECONSTRUCTION). Model ``A`` (Scenario A): x = q, the inertial velocity u_k known
and held over the step, x- = x + T_s u, P- = P + Q_A with Q_A per step of the nominal period.
Model ``B`` (Scenario B): x = (q, q'), x- = A_B x, P- = A_B P A_B^T + Q_B, Q_B the continuous
white-noise-acceleration matrix of density q~. The update stacks the ranges that arrived,

    h_i = sqrt(||p_i - q-||^2 + dz_i^2),   H_i = [(q- - p_i)^T / h_i, 0],   R = sigma^2 I,

in Joseph form (the base `ExtendedKalmanFilter`). A measurement's known signal is one row
(p_x, p_y, dz) per range: the tracker's reported position and its depth offset to the target.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from etcsim.estimation.kalman import ExtendedKalmanFilter, Measurement
from etcsim.estimation.motion import scaled_sample_noise, transition, white_noise_acceleration
from etcsim.estimation.ranges import range_state_jacobian, slant_range

__all__ = ["RangeArrayEKF"]

# No update while a tracker sits on the estimated target (spec 04 §7.1 guard).
_MIN_RANGE = 1e-6


class RangeArrayEKF(ExtendedKalmanFilter):
    """The EKF of one target from the ranges of several trackers (spec 05 §5.2).

    Parameters
    ----------
    model : {"A", "B"}
        Known velocity (x = q) or constant velocity (x = (q, q')).
    sigma : float
        Range noise standard deviation, m.
    q_a : float
        Model A: Q_A = q_a I_2 per step of `period`, m^2.
    q_tilde : float
        Model B: white-noise acceleration density q~, m^2/s^3.
    period : float
        The nominal step T_s of Q_A, s.
    """

    def __init__(
        self, model: Literal["A", "B"], sigma: float, q_a: float, q_tilde: float, period: float
    ):
        if model not in ("A", "B"):
            raise ValueError(f"`model` must be 'A' or 'B', found {model!r}")
        if not sigma > 0.0:
            raise ValueError(f"`sigma` must be > 0, found {sigma}")
        self.model, self.sigma = model, float(sigma)
        self.q_a, self.q_tilde, self.period = float(q_a), float(q_tilde), float(period)
        self.n = 2 if model == "A" else 4

    def measurement(self, t: float, ranges, positions, depth_offsets) -> Measurement:
        """The ranges taken at `t` from trackers at `positions` (m, 2) with offsets (m,)."""
        known = np.column_stack([np.asarray(positions, dtype=float), depth_offsets])
        return Measurement(t, ranges, known)

    def step_matrices(self, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """(Phi(dt), Q(dt)) of the prediction x- = Phi x (+ dt u for model A), P- = Phi P Phi^T + Q,
        for callers that propagate a covariance or an information matrix themselves."""
        return self._transition(dt), self._process_noise(dt)

    def _transition(self, dt: float) -> np.ndarray:
        return np.eye(2) if self.model == "A" else transition(dt, 2, 1)

    def _process_noise(self, dt: float) -> np.ndarray:
        if self.model == "A":
            return scaled_sample_noise(self.q_a * np.eye(2), dt, self.period)
        return white_noise_acceleration(self.q_tilde, dt, 2, 1)

    def _input_matrix(self, dt: float) -> np.ndarray:
        """Model A: the known velocity held over the step, Gamma = dt I."""
        if self.model != "A":
            raise ValueError("model B takes no input `u`: its velocity is estimated")
        return dt * np.eye(2)

    def _measure(self, x: np.ndarray, y: Measurement) -> np.ndarray:
        known = y.known
        return slant_range(known[:, :2], x[:2], known[:, 2])

    def _measurement_matrix(self, x: np.ndarray, y: Measurement) -> np.ndarray:
        return np.vstack([range_state_jacobian(row[:2], x, 2, row[2]) for row in y.known])

    def _measurement_noise(self, y: Measurement) -> np.ndarray:
        return self.sigma**2 * np.eye(y.value.size)

    def _degenerate(self, x: np.ndarray, y: Measurement) -> bool:
        return bool(np.any(self._measure(x, y) < _MIN_RANGE))
