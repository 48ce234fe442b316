"""Discrete Kalman filters written once against model hooks (style C2; spec 04 §7, spec 05 §5.2).

`KalmanFilter` is the linear filter and the base of every filter in etcsim;
`ExtendedKalmanFilter` differs from it in one hook. A concrete filter is a subclass that
supplies its model: the transition Phi(dt), the process noise Q(dt), the measurement matrix H
(or the Jacobian of h), the measurement noise R and, where the model has one, the input matrix.

Filters are passive and pure: ``predict`` and ``update`` take an `Estimate` and return a new
value, and never keep the state themselves, so one filter object serves any number of tracks and
replicas. Measurements must come in timestamp order: `update` refuses one older than the
estimate and says so in the returned `Update`, whose ``status`` a caller counts (spec 04 §7.5:
"a message older than the filter time is dropped and counted").
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Literal

import numpy as np

from etcsim.estimation.gaussian import Estimate, symmetrise

__all__ = ["ExtendedKalmanFilter", "KalmanFilter", "Measurement", "Update"]


@dataclass(frozen=True, slots=True, eq=False)
class Measurement:
    """A measurement y taken at time t, with the known signals its model reads (spec 04 §7.5).

    Parameters
    ----------
    t : float
        Sampling instant in seconds.
    value : array_like, shape (m,) or scalar
        The measured vector y (a scalar becomes shape (1,)).
    known : array_like, optional
        Known signals at t that the measurement model needs and the state does not hold, for
        example the measured tracker position p_m of a range, or lambda_k for navigation. Its
        meaning and shape are the model's.
    """

    t: float
    value: np.ndarray
    known: np.ndarray | None = None

    def __post_init__(self) -> None:
        if not np.isfinite(self.t):
            raise ValueError(f"measurement time must be finite, found {self.t}")
        value = np.atleast_1d(np.array(self.value, dtype=float))
        if value.ndim != 1 or not np.all(np.isfinite(value)):
            raise ValueError(f"measurement at t={self.t:.12g} must be a finite vector: {value}")
        value.flags.writeable = False
        object.__setattr__(self, "t", float(self.t))
        object.__setattr__(self, "value", value)
        if self.known is not None:
            known = np.array(self.known, dtype=float)
            known.flags.writeable = False
            object.__setattr__(self, "known", known)


@dataclass(frozen=True, slots=True, eq=False)
class Update:
    """What `KalmanFilter.update` did with one measurement (spec 04 §7.5: refusals counted).

    Parameters
    ----------
    status : {"applied", "late", "degenerate"}
        ``applied``: the posterior is in `estimate`. ``late``: the measurement is older than the
        estimate and was refused. ``degenerate``: the model cannot linearise at the prior mean
        (spec 04 §7.1: the tracker is on the estimated target) and the update was skipped.
    prior : Estimate
        The estimate the measurement was applied to.
    estimate : Estimate
        The posterior, or `prior` itself when the update was refused or skipped.
    innovation : ndarray, shape (m,), or None
        y - h(x^-), None unless applied.
    innovation_cov : ndarray, shape (m, m), or None
        S = H P^- H^T + R, None unless applied.
    """

    status: Literal["applied", "late", "degenerate"]
    prior: Estimate
    estimate: Estimate
    innovation: np.ndarray | None = None
    innovation_cov: np.ndarray | None = None

    @property
    def applied(self) -> bool:
        """Whether the measurement was used (a caller counts the others by ``status``)."""
        return self.status == "applied"


class KalmanFilter(ABC):
    r"""Linear discrete Kalman filter, Joseph-form update (spec 04 §7.1, spec 05 §5.2); the base.

    .. math::

        x^- = \Phi(\Delta) x + \Gamma(\Delta) u, \qquad
        P^- = \Phi P \Phi^\top + Q(\Delta),

        \nu = y - h(x^-), \quad S = H P^- H^\top + R, \quad K = P^- H^\top S^{-1},

        x^+ = x^- + K \nu, \qquad
        P^+ = (I - K H) P^- (I - K H)^\top + K R K^\top .

    Here h(x) = H x. Every covariance is symmetrised after each step (spec 04 §7).

    Rules for subclasses:

    1. `_transition(dt)` returns Phi(dt), shape (n, n), for any dt >= 0.
    2. `_process_noise(dt)` returns Q(dt), shape (n, n), symmetric positive semidefinite, and
       names its convention (see `etcsim.estimation.motion`).
    3. `_measurement_matrix(x, y)` returns H, shape (m, n), for measurement `y`; a linear model
       ignores `x` (H may still vary with time or ``y.known``, as the LTV rows of spec 04 §7.3);
       an extended model returns the Jacobian of h at `x`.
    4. `_measurement_noise(y)` returns R, shape (m, m), symmetric positive definite.
    5. A model with an input overrides `_input_matrix(dt)`, returning Gamma(dt), shape (n, p),
       so that ``u`` of `predict` adds Gamma u: for a velocity sample held over the step
       (zero-order hold) Gamma = dt B; for a displacement increment Delta-lambda over the step
       Gamma = B (spec 04 §7.2). The default refuses any ``u``.
    6. A model whose linearisation can be undefined overrides `_degenerate(x, y)`, True where
       the update must be skipped (spec 04 §7.1 guard); the default is never.
    7. Hooks are pure: they read the filter's constant attributes and their arguments only.
    """

    def predict(self, est: Estimate, t: float, u: np.ndarray | None = None) -> Estimate:
        """Propagate `est` to time `t` >= ``est.t``; `u` is an input sample or increment (rule 5).

        Parameters
        ----------
        est : Estimate
            The estimate at ``est.t``.
        t : float
            Target time in seconds.
        u : array_like, shape (p,), optional
            Input over [est.t, t]: what it means is fixed by the model's `_input_matrix`.

        Returns
        -------
        Estimate
            At time `t`.

        Raises
        ------
        ValueError
            If `t` is before ``est.t``, or `u` is given to a model without input.
        """
        dt = float(t) - est.t
        if dt < 0.0:
            raise ValueError(f"cannot predict backwards from t={est.t:.12g} to t={t:.12g}")
        phi = self._transition(dt)
        mean = phi @ est.mean
        if u is not None:
            mean = mean + self._input_matrix(dt) @ np.asarray(u, dtype=float)
        cov = symmetrise(phi @ est.cov @ phi.T + self._process_noise(dt))
        return Estimate(t, mean, cov)

    def update(self, est: Estimate, y: Measurement) -> Update:
        """Correct `est` with `y` taken at ``est.t`` (Joseph form); refuse `y` if it is older.

        Parameters
        ----------
        est : Estimate
            The prior, already predicted to ``y.t``.
        y : Measurement

        Returns
        -------
        Update
            Status, prior, posterior, innovation and its covariance.

        Raises
        ------
        ValueError
            If `y` is newer than `est` (predict first), or shapes do not match.
        """
        if y.t < est.t:
            return Update("late", est, est)
        if y.t > est.t:
            raise ValueError(
                f"measurement at t={y.t:.12g} is ahead of the estimate at t={est.t:.12g}; "
                "predict first"
            )
        x, p = est.mean, est.cov
        if self._degenerate(x, y):
            return Update("degenerate", est, est)
        h, hm, r = self._measure(x, y), self._measurement_matrix(x, y), self._measurement_noise(y)
        m = y.value.size
        if h.shape != (m,) or hm.shape != (m, x.size) or r.shape != (m, m):
            raise ValueError(
                f"measurement of size {m} at t={y.t:.12g} against h {h.shape}, H {hm.shape}, "
                f"R {r.shape}"
            )
        innovation = y.value - h
        s = symmetrise(hm @ p @ hm.T + r)
        gain = np.linalg.solve(s, hm @ p).T
        i_kh = np.eye(x.size) - gain @ hm
        cov = symmetrise(i_kh @ p @ i_kh.T + gain @ r @ gain.T)
        return Update("applied", est, Estimate(y.t, x + gain @ innovation, cov), innovation, s)

    def step(self, est: Estimate, y: Measurement, u: np.ndarray | None = None) -> Update:
        """Predict `est` to ``y.t`` with input `u`, then update; a late `y` is refused untouched.

        Parameters
        ----------
        est : Estimate
        y : Measurement
        u : array_like, shape (p,), optional
            Input over [est.t, y.t], as in `predict`.

        Returns
        -------
        Update
            Its ``prior`` is the prediction to ``y.t`` (or `est` itself when late).
        """
        if y.t < est.t:
            return Update("late", est, est)
        return self.update(self.predict(est, y.t, u), y)

    def _measure(self, x: np.ndarray, y: Measurement) -> np.ndarray:
        """h(x) = H x of the linear model; the hook `ExtendedKalmanFilter` replaces."""
        return self._measurement_matrix(x, y) @ x

    @abstractmethod
    def _transition(self, dt: float) -> np.ndarray:
        """Phi(dt), rule 1."""

    @abstractmethod
    def _process_noise(self, dt: float) -> np.ndarray:
        """Q(dt), rule 2."""

    @abstractmethod
    def _measurement_matrix(self, x: np.ndarray, y: Measurement) -> np.ndarray:
        """H, rule 3."""

    @abstractmethod
    def _measurement_noise(self, y: Measurement) -> np.ndarray:
        """R, rule 4."""

    def _input_matrix(self, dt: float) -> np.ndarray:
        """Gamma(dt), rule 5; this model takes no input."""
        raise ValueError(f"{type(self).__name__} takes no input `u`")

    def _degenerate(self, x: np.ndarray, y: Measurement) -> bool:
        """Rule 6: whether the update must be skipped at prior mean `x`."""
        return False


class ExtendedKalmanFilter(KalmanFilter):
    """The extended Kalman filter: the KF with a nonlinear h, linearised at the prior mean.

    The innovation is y - h(x^-) with the model's own h, and H (rule 3 of `KalmanFilter`) is the
    Jacobian dh/dx at x^-; everything else is the KF's. A subclass also implements `_measure`.
    """

    @abstractmethod
    def _measure(self, x: np.ndarray, y: Measurement) -> np.ndarray:
        """h(x), shape (m,), the predicted measurement at state `x`."""
