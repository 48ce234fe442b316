"""The four range filters of spec 04 §7, each a thin model over `etcsim.estimation.kalman`.

* `RangeEKF`: the EKF on the nonlinear target model, x = (q[, v[, a]]), h = ||p_m - q|| (§7.1,
  §7.2).
* `RangeLTVKF`: the Kalman filter on the augmented LTV system of Method 2 (§4.3, §4.4, §7.3),
  z = (scalars, q(t)[, v[, a]]), y = r_m^2 - ||p_m||^2 = C(t) z.
* `NavEKF`: single-beacon navigation, x = (rho, v_c) with rho = p - s (§6, §7.2).
* `NavLTVKF`: navigation on the LTV system (4.73)-(4.77), z = (scalars, rho(t), v_c),
  y = r_m^2 + ||lambda_k||^2.

Every filter uses the spec 04 noise convention (`scaled_sample_noise`: Q per sample of the
nominal period, Q_d = Q dt / T_s). A filter is passive, as its base: ``prior`` builds the first
`Estimate`, ``measurement`` wraps a sample in the `Measurement` its model reads, and
``predict``/``update``/``step`` are the base's. The navigation filters take an input over each
step: a velocity sample u_m held over the step (zero-order hold, ``increments="velocity"``) or
an exact displacement increment Delta-lambda (``increments="displacement"``), spec 04 §7.2.
The known signal lambda_k of `NavLTVKF` is the caller's: the sum of the same inputs, from
lambda(t0) = 0 (spec 04 §7.3).
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from etcsim.estimation.gaussian import Estimate
from etcsim.estimation.kalman import ExtendedKalmanFilter, KalmanFilter, Measurement
from etcsim.estimation.motion import scaled_sample_noise, state_dim, transition
from etcsim.estimation.ranges import range_state_jacobian, slant_range
from etcsim.observability.regressors import lift, ltv_model, model_degree

__all__ = ["NavEKF", "NavLTVKF", "RangeEKF", "RangeLTVKF"]

TargetFilterModel = Literal["fixed", "const_velocity", "const_accel"]
Increments = Literal["velocity", "displacement"]

_TARGET_MODELS = ("fixed", "const_velocity", "const_accel")

# Spec 04 §7.1 guard: no update while the tracker sits on the estimated target.
_MIN_RANGE = 1e-6


def _degree(model: str) -> int:
    """Polynomial degree of a filter's target model (spec 04 §2.1); refuses the others."""
    if model not in _TARGET_MODELS:
        raise ValueError(f"`model` must be one of {list(_TARGET_MODELS)}, found {model!r}")
    return model_degree(model)


def _nilpotent_exp(a: np.ndarray, dt: float) -> np.ndarray:
    """exp(A dt) of a nilpotent A as its finite series I + A dt + (A dt)^2 / 2 + ... (4.32)."""
    term = out = np.eye(len(a))
    for j in range(1, len(a) + 1):
        term = term @ a * (dt / j)
        if not term.any():
            break
        out = out + term
    return out


class _SampleNoise:
    """Q_d = Q dt / T_s (spec 04 §7) and the scalar range noise R, shared by the four filters."""

    def _set_noise(self, q: np.ndarray, r: float, ts_nominal: float, n: int) -> None:
        self.q = np.array(q, dtype=float)
        if self.q.shape != (n, n):
            raise ValueError(f"`Q` must have shape ({n}, {n}), found {self.q.shape}")
        if not r > 0.0:
            raise ValueError(f"`R` must be > 0, found {r}")
        self.r = np.array([[float(r)]])
        self.ts_nominal = float(ts_nominal)
        scaled_sample_noise(self.q, 0.0, self.ts_nominal)  # validates the period

    def _process_noise(self, dt: float) -> np.ndarray:
        return scaled_sample_noise(self.q, dt, self.ts_nominal)

    def _measurement_noise(self, y: Measurement) -> np.ndarray:
        return self.r


class RangeEKF(_SampleNoise, ExtendedKalmanFilter):
    """Spec 04 §7.1-§7.2: EKF on x = (q[, v[, a]]), range to the measured tracker position.

    Parameters
    ----------
    model : {"fixed", "const_velocity", "const_accel"}
        Target model A, B or C of spec 04 §2.1.
    dim : int
        Spatial dimension n.
    Q : array_like, shape ((k+1) n, (k+1) n)
        Process noise per nominal sample.
    R : float
        Range noise variance, m^2.
    ts_nominal : float
        Nominal sample period T_s of `Q`, in s.
    """

    def __init__(self, model: TargetFilterModel, dim: int, Q, R: float, ts_nominal: float):
        self.model, self.dim, self.degree = model, int(dim), _degree(model)
        self._set_noise(Q, R, ts_nominal, state_dim(self.dim, self.degree))

    def prior(self, t0: float, x0, P0) -> Estimate:
        """The initial estimate N(x0, P0) at `t0`."""
        return Estimate(t0, x0, P0)

    def measurement(self, t: float, r_m: float, p_m: np.ndarray) -> Measurement:
        """Range `r_m` taken at `t` from the measured tracker position `p_m`."""
        return Measurement(t, r_m, p_m)

    def position(self, est: Estimate) -> np.ndarray:
        """q-hat."""
        return est.mean[: self.dim]

    def velocity(self, est: Estimate) -> np.ndarray | None:
        """v-hat, None for the fixed target."""
        return est.mean[self.dim : 2 * self.dim] if self.degree else None

    def _transition(self, dt: float) -> np.ndarray:
        return transition(dt, self.dim, self.degree)

    def _measure(self, x: np.ndarray, y: Measurement) -> np.ndarray:
        return np.atleast_1d(slant_range(y.known, x[: self.dim]))

    def _measurement_matrix(self, x: np.ndarray, y: Measurement) -> np.ndarray:
        return range_state_jacobian(y.known, x, self.dim)

    def _degenerate(self, x: np.ndarray, y: Measurement) -> bool:
        return bool(slant_range(y.known, x[: self.dim]) < _MIN_RANGE)


class RangeLTVKF(_SampleNoise, KalmanFilter):
    """Spec 04 §7.3: KF on the augmented LTV system z' = A z, y = r^2 - ||p||^2 = C(t) z.

    The time origin `t0` of C(t) (delta = t - t0) is fixed at construction.

    Parameters
    ----------
    model : {"fixed", "const_velocity", "const_accel"}
        Target model A, B or C.
    dim : int
        Spatial dimension n.
    Q : array_like, shape (m, m)
        Process noise per nominal sample, in the order of z.
    R : float
        Variance of the pseudo-measurement y, m^4 (spec 04 §11 item 12: 100 as given).
    t0 : float
        Time origin of the regressor, in s.
    ts_nominal : float
        Nominal sample period of `Q`, in s.
    """

    def __init__(
        self, model: TargetFilterModel, dim: int, Q, R: float, t0: float, ts_nominal: float
    ):
        self.model, self.dim, self.degree = model, int(dim), _degree(model)
        self.a, _, self._row = ltv_model(model, self.dim)
        self.t0 = float(t0)
        self._set_noise(Q, R, ts_nominal, len(self.a))
        # z ends with the kinematic blocks (q, v, a); the scalar lift entries come first.
        self.offset = len(self.a) - state_dim(self.dim, self.degree)

    def prior(self, x0, P0) -> Estimate:
        """N(f(x0), P0) at t0: the lift of the kinematic prior x0 = (q0[, v0[, a0]]) (§7.3)."""
        return Estimate(self.t0, lift(self.model, np.asarray(x0, dtype=float)), P0)

    def measurement(self, t: float, r_m: float, p_m: np.ndarray) -> Measurement:
        """The pseudo-measurement r_m^2 - ||p_m||^2 at `t`, with p_m as its known signal."""
        p_m = np.asarray(p_m, dtype=float)
        return Measurement(t, r_m**2 - p_m @ p_m, p_m)

    def position(self, est: Estimate) -> np.ndarray:
        """q-hat = z_4 (the current position block)."""
        return est.mean[self.offset : self.offset + self.dim]

    def velocity(self, est: Estimate) -> np.ndarray | None:
        """v-hat = z_5, None for the fixed target."""
        lo = self.offset + self.dim
        return est.mean[lo : lo + self.dim] if self.degree else None

    def _transition(self, dt: float) -> np.ndarray:
        return _nilpotent_exp(self.a, dt)

    def _measurement_matrix(self, x: np.ndarray, y: Measurement) -> np.ndarray:
        return np.atleast_2d(self._row(y.t, y.known, self.t0))


class _Navigation(_SampleNoise):
    """Shared by the two navigation filters: the beacon and the input convention."""

    def _set_navigation(self, s, increments: Increments) -> None:
        self.s = np.array(s, dtype=float)
        if self.s.ndim != 1 or self.s.size not in (2, 3):
            raise ValueError(f"beacon `s` must be a 2- or 3-vector, found shape {self.s.shape}")
        if increments not in ("velocity", "displacement"):
            raise ValueError(
                f"`increments` must be 'velocity' or 'displacement', found {increments!r}"
            )
        self.dim, self.increments = self.s.size, increments

    def _input_gain(self, dt: float, b: np.ndarray) -> np.ndarray:
        """Gamma = dt B for a held velocity sample, B for a displacement increment (§7.2)."""
        return b * dt if self.increments == "velocity" else b


class NavEKF(_Navigation, ExtendedKalmanFilter):
    """Spec 04 §7.2: navigation EKF on x = (rho, v_c), rho = p - s, h = ||rho||.

    Parameters
    ----------
    s : array_like, shape (n,)
        Beacon position.
    Q : array_like, shape (2n, 2n)
        Process noise per nominal sample.
    R : float
        Range noise variance, m^2.
    ts_nominal : float
        Nominal sample period of `Q`, in s.
    increments : {"velocity", "displacement"}
        What ``u`` of `predict` is: a velocity sample held over the step, or Delta-lambda.
    """

    def __init__(self, s, Q, R: float, ts_nominal: float, increments: Increments = "velocity"):
        self._set_navigation(s, increments)
        self._set_noise(Q, R, ts_nominal, 2 * self.dim)
        self._b = np.vstack([np.eye(self.dim), np.zeros((self.dim, self.dim))])

    def prior(self, t0: float, p0, vc0, P0) -> Estimate:
        """N((p0 - s, vc0), P0) at `t0` from the vehicle's position and current estimates."""
        return Estimate(t0, np.concatenate([np.asarray(p0, dtype=float) - self.s, vc0]), P0)

    def measurement(self, t: float, r_m: float) -> Measurement:
        """Range `r_m` to the beacon at `t`."""
        return Measurement(t, r_m)

    def position(self, est: Estimate) -> np.ndarray:
        """p-hat = rho-hat + s."""
        return est.mean[: self.dim] + self.s

    def current(self, est: Estimate) -> np.ndarray:
        """v_c-hat."""
        return est.mean[self.dim :]

    def _transition(self, dt: float) -> np.ndarray:
        return transition(dt, self.dim, 1)

    def _input_matrix(self, dt: float) -> np.ndarray:
        return self._input_gain(dt, self._b)

    def _measure(self, x: np.ndarray, y: Measurement) -> np.ndarray:
        return np.atleast_1d(slant_range(np.zeros(self.dim), x[: self.dim]))

    def _measurement_matrix(self, x: np.ndarray, y: Measurement) -> np.ndarray:
        return range_state_jacobian(np.zeros(self.dim), x, self.dim)

    def _degenerate(self, x: np.ndarray, y: Measurement) -> bool:
        return bool(np.linalg.norm(x[: self.dim]) < _MIN_RANGE)


class NavLTVKF(_Navigation, KalmanFilter):
    """Spec 04 §7.3 (NAV row): z' = A_N z + B_N u, y = r^2 + ||lambda||^2 = C_N(t) z (4.77).

    Parameters
    ----------
    s : array_like, shape (n,)
        Beacon position.
    Q : array_like, shape (3 + 2n, 3 + 2n)
        Process noise per nominal sample, in the order of z.
    R : float
        Variance of the pseudo-measurement, m^4.
    t0 : float
        Time origin of the regressor and of lambda, in s.
    ts_nominal : float
        Nominal sample period of `Q`, in s.
    increments : {"velocity", "displacement"}
        As for `NavEKF`.
    """

    def __init__(
        self,
        s,
        Q,
        R: float,
        t0: float,
        ts_nominal: float,
        increments: Increments = "velocity",
    ):
        self._set_navigation(s, increments)
        self.a, self._b, self._row = ltv_model("nav_current", self.dim)
        self.t0 = float(t0)
        self._set_noise(Q, R, ts_nominal, len(self.a))
        self.offset = len(self.a) - 2 * self.dim

    def prior(self, p0, vc0, P0) -> Estimate:
        """N(f(rho0, vc0), P0) at t0: the lift of the prior with rho0 = p0 - s (§7.3)."""
        rho0 = np.asarray(p0, dtype=float) - self.s
        return Estimate(self.t0, lift("nav_current", np.concatenate([rho0, vc0])), P0)

    def measurement(self, t: float, r_m: float, lam: np.ndarray) -> Measurement:
        """The pseudo-measurement r_m^2 + ||lambda||^2 at `t`, lambda its known signal."""
        lam = np.asarray(lam, dtype=float)
        return Measurement(t, r_m**2 + lam @ lam, lam)

    def position(self, est: Estimate) -> np.ndarray:
        """p-hat = z_4 + s."""
        return est.mean[self.offset : self.offset + self.dim] + self.s

    def current(self, est: Estimate) -> np.ndarray:
        """v_c-hat = z_5."""
        return est.mean[self.offset + self.dim :]

    def _transition(self, dt: float) -> np.ndarray:
        return _nilpotent_exp(self.a, dt)

    def _input_matrix(self, dt: float) -> np.ndarray:
        return self._input_gain(dt, self._b)

    def _measurement_matrix(self, x: np.ndarray, y: Measurement) -> np.ndarray:
        return np.atleast_2d(self._row(y.t, y.known, self.t0))
