"""The filter base: KF against closed forms and batch least squares, EKF, Joseph form, order."""

import numpy as np
import pytest

from etcsim.estimation.gaussian import Estimate
from etcsim.estimation.kalman import ExtendedKalmanFilter, KalmanFilter, Measurement
from etcsim.estimation.motion import scaled_sample_noise, transition, white_noise_acceleration
from etcsim.estimation.ranges import range_state_jacobian, slant_range


class RandomWalk(KalmanFilter):
    """x' = w, y = x + v: Q = q per sample of period ts (spec 04 convention), R = r."""

    def __init__(self, q, r, ts):
        self.q, self.r, self.ts = np.array([[q]]), np.array([[r]]), ts

    def _transition(self, dt):
        return np.eye(1)

    def _process_noise(self, dt):
        return scaled_sample_noise(self.q, dt, self.ts)

    def _measurement_matrix(self, x, y):
        return np.eye(1)

    def _measurement_noise(self, y):
        return self.r


class PositionCv(KalmanFilter):
    """Constant velocity in `dim` dimensions with white acceleration q~; y = q + v, R = r I."""

    def __init__(self, dim, q_tilde, r):
        self.dim, self.q_tilde, self.r = dim, q_tilde, r
        self.h = np.hstack([np.eye(dim), np.zeros((dim, dim))])

    def _transition(self, dt):
        return transition(dt, self.dim, 1)

    def _process_noise(self, dt):
        return white_noise_acceleration(self.q_tilde, dt, self.dim, 1)

    def _measurement_matrix(self, x, y):
        return self.h

    def _measurement_noise(self, y):
        return self.r * np.eye(self.dim)


class PositionCvExtended(ExtendedKalmanFilter, PositionCv):
    """The same model through the EKF: h written out component by component."""

    def _measure(self, x, y):
        return np.array([x[i] for i in range(self.dim)])


class RangeCv(ExtendedKalmanFilter, PositionCv):
    """Spec 04 §7.1: range from the tracker position y.known to a constant-velocity target."""

    def _measure(self, x, y):
        return np.atleast_1d(slant_range(y.known, x[: self.dim]))

    def _measurement_matrix(self, x, y):
        return range_state_jacobian(y.known, x, self.dim)

    def _measurement_noise(self, y):
        return np.array([[self.r]])

    def _degenerate(self, x, y):
        return bool(slant_range(y.known, x[: self.dim]) < 1e-6)


class NavEkf(ExtendedKalmanFilter):
    """Spec 04 §7.2 navigation EKF, x = (rho, v_c): u is a velocity sample (ZOH) or Delta-lambda."""

    def __init__(self, q, r, ts, displacement):
        self.q, self.r, self.ts, self.displacement = q, r, ts, displacement

    def _transition(self, dt):
        return transition(dt, 3, 1)

    def _process_noise(self, dt):
        return scaled_sample_noise(self.q, dt, self.ts)

    def _input_matrix(self, dt):
        return (1.0 if self.displacement else dt) * np.vstack([np.eye(3), np.zeros((3, 3))])

    def _measure(self, x, y):
        return np.atleast_1d(slant_range(np.zeros(3), x[:3]))

    def _measurement_matrix(self, x, y):
        return range_state_jacobian(np.zeros(3), x, 3)

    def _measurement_noise(self, y):
        return np.array([[self.r]])


def test_random_walk_reaches_the_riccati_steady_state():
    """Scalar x' = w, y = x + v: the prior variance tends to (q + sqrt(q^2 + 4 q r)) / 2 and the
    posterior to P- r / (P- + r), to 1e-12 relative after 200 steps."""
    q, r = 0.3, 2.0
    kf = RandomWalk(q, r, ts=0.5)
    est = Estimate(0.0, [0.0], [[100.0]])
    for k in range(1, 201):
        upd = kf.step(est, Measurement(0.5 * k, 0.0))
        est = upd.estimate
    prior = (q + np.sqrt(q * q + 4 * q * r)) / 2
    assert upd.prior.cov[0, 0] == pytest.approx(prior, rel=1e-12)
    assert est.cov[0, 0] == pytest.approx(prior * r / (prior + r), rel=1e-12)
    assert upd.innovation_cov[0, 0] == pytest.approx(prior + r, rel=1e-12)


def test_kf_equals_batch_least_squares(rng):
    """With Q = 0 the KF at t_N is the weighted least-squares fit of the prior and every
    measurement, mapped by Phi(t_N) (independent lstsq solution; 1e-9 relative)."""
    kf = PositionCv(2, 0.0, 0.5)
    times = np.sort(rng.uniform(0.0, 20.0, 40))
    x_true = np.array([3.0, -4.0, 0.5, 0.2])
    m0, p0 = np.array([0.0, 0.0, 0.0, 0.0]), np.diag([100.0, 100.0, 1.0, 1.0])
    ys = [kf.h @ transition(t, 2, 1) @ x_true + rng.normal(0, np.sqrt(0.5), 2) for t in times]
    est = Estimate(0.0, m0, p0)
    for t, y in zip(times, ys, strict=True):
        est = kf.step(est, Measurement(t, y)).estimate
    rows = [np.diag(1 / np.sqrt(np.diag(p0)))]
    rhs = [rows[0] @ m0]
    for t, y in zip(times, ys, strict=True):
        rows.append(kf.h @ transition(t, 2, 1) / np.sqrt(0.5))
        rhs.append(y / np.sqrt(0.5))
    a, b = np.vstack(rows), np.concatenate(rhs)
    x0_hat = np.linalg.lstsq(a, b, rcond=None)[0]
    phi = transition(times[-1], 2, 1)
    np.testing.assert_allclose(est.mean, phi @ x0_hat, rtol=1e-9)
    np.testing.assert_allclose(est.cov, phi @ np.linalg.inv(a.T @ a) @ phi.T, rtol=1e-9)


def test_ekf_reduces_to_the_kf_for_a_linear_measurement(rng):
    """Same model, h = H x written out: EKF and KF agree to 1e-13 over 100 steps."""
    kf, ekf = PositionCv(3, 1e-3, 0.2), PositionCvExtended(3, 1e-3, 0.2)
    a = b = Estimate(0.0, rng.standard_normal(6), np.eye(6))
    for k in range(1, 101):
        y = Measurement(0.1 * k, rng.standard_normal(3))
        ua, ub = kf.step(a, y), ekf.step(b, y)
        a, b = ua.estimate, ub.estimate
        np.testing.assert_allclose(ub.innovation, ua.innovation, rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(b.mean, a.mean, rtol=1e-13)
    np.testing.assert_allclose(b.cov, a.cov, rtol=1e-13)


def smallest_correlation_eigenvalue(p):
    """lambda_min of D^-1/2 P D^-1/2 (D = diag P): a scale-free definiteness margin."""
    d = 1.0 / np.sqrt(np.diag(p))
    return np.linalg.eigvalsh(d[:, None] * p * d[None, :])[0]


def is_positive_definite(p):
    try:
        np.linalg.cholesky(0.5 * (p + p.T))
    except np.linalg.LinAlgError:
        return False
    return True


def test_joseph_form_stays_symmetric_positive_definite_over_1000_updates():
    """Position fixes with R = 1e-10 against a prior of 1e8: over 1000 updates every posterior is
    exactly symmetric with correlation eigenvalues > 0.1, while the short form (I - K H) P of the
    same step loses definiteness."""
    kf = PositionCv(2, 1e-6, 1e-10)
    est = Estimate(0.0, np.zeros(4), 1e8 * np.eye(4))
    short_form_failures = 0
    for k in range(1, 1001):
        y = Measurement(0.01 * k, [np.sin(0.01 * k), np.cos(0.01 * k)])
        upd = kf.step(est, y)
        est = upd.estimate
        assert np.array_equal(est.cov, est.cov.T)
        assert smallest_correlation_eigenvalue(est.cov) > 0.1
        p = upd.prior.cov
        gain = p @ kf.h.T @ np.linalg.inv(upd.innovation_cov)
        short_form_failures += not is_positive_definite((np.eye(4) - gain @ kf.h) @ p)
    assert short_form_failures >= 1


def test_update_records_innovation_and_its_covariance():
    """nu = r - ||p - q^-||, S = H P- H^T + R for a range (spec 04 §7.1), to 1e-14."""
    ekf = RangeCv(2, 1e-4, 0.25)
    prior = Estimate(1.0, [10.0, 0.0, 0.1, 0.0], np.diag([4.0, 9.0, 1.0, 1.0]))
    upd = ekf.update(prior, Measurement(1.0, 12.0, known=[0.0, 0.0]))
    assert upd.applied and upd.prior is prior
    assert upd.innovation == pytest.approx([2.0], rel=1e-14)
    assert upd.innovation_cov.shape == (1, 1)
    assert upd.innovation_cov[0, 0] == pytest.approx(4.0 + 0.25, rel=1e-14)
    assert upd.estimate.mean[0] == pytest.approx(10.0 + 4.0 / 4.25 * 2.0, rel=1e-14)


def test_late_measurements_are_refused_and_countable():
    """A measurement older than the estimate leaves it untouched with status "late" (spec 04
    §7.5: dropped and counted); the rest are applied in order."""
    kf = RandomWalk(0.1, 1.0, 1.0)
    est = Estimate(0.0, [0.0], [[1.0]])
    statuses = []
    for t in (1.0, 2.0, 1.5, 3.0, 3.0, 0.5):
        upd = kf.step(est, Measurement(t, t))
        statuses.append(upd.status)
        est = upd.estimate
    assert statuses == ["applied", "applied", "late", "applied", "applied", "late"]
    late = kf.update(est, Measurement(2.0, 0.0))
    assert late.status == "late" and late.estimate is est and late.innovation is None
    assert est.t == 3.0


def test_degenerate_geometry_skips_the_update():
    """Spec 04 §7.1 guard: with the tracker on the estimated target the update is skipped."""
    ekf = RangeCv(2, 1e-4, 0.25)
    prior = Estimate(0.0, [1.0, 2.0, 0.0, 0.0], np.eye(4))
    upd = ekf.update(prior, Measurement(0.0, 3.0, known=[1.0, 2.0]))
    assert upd.status == "degenerate" and not upd.applied and upd.estimate is prior


def test_time_order_and_input_errors():
    kf = RandomWalk(0.1, 1.0, 1.0)
    est = Estimate(2.0, [0.0], [[1.0]])
    with pytest.raises(ValueError, match=r"cannot predict backwards from t=2 to t=1"):
        kf.predict(est, 1.0)
    with pytest.raises(ValueError, match=r"measurement at t=3 is ahead of the estimate at t=2"):
        kf.update(est, Measurement(3.0, 0.0))
    with pytest.raises(ValueError, match=r"RandomWalk takes no input `u`"):
        kf.predict(est, 3.0, u=[1.0])
    with pytest.raises(ValueError, match=r"measurement of size 2 at t=2"):
        kf.update(est, Measurement(2.0, [0.0, 1.0]))


def test_input_is_a_velocity_sample_or_a_displacement_increment():
    """Spec 04 §7.2: rho- = rho + dt (u_m + v_c) with a velocity sample, rho + dlam + dt v_c with
    an increment; covariance unaffected by the input (exact)."""
    est = Estimate(0.0, [1.0, 2.0, 3.0, 0.1, 0.2, 0.3], np.eye(6))
    q = 1e-4 * np.eye(6)
    zoh = NavEkf(q, 1.0, 0.1, displacement=False).predict(est, 0.5, u=[2.0, 0.0, -1.0])
    inc = NavEkf(q, 1.0, 0.1, displacement=True).predict(est, 0.5, u=[1.0, 0.0, -0.5])
    expected = [1.0 + 0.05 + 1.0, 2.0 + 0.1, 3.0 + 0.15 - 0.5, 0.1, 0.2, 0.3]
    np.testing.assert_allclose(zoh.mean, expected, rtol=1e-15)
    np.testing.assert_allclose(inc.mean, expected, rtol=1e-15)
    np.testing.assert_array_equal(zoh.cov, inc.cov)


def rt14_truth():
    """Spec 04 RT-9/RT-14: Example 2 with u_z = -0.3, beacon (0, 0, -50), p0 = 0."""
    t = 0.1 * np.arange(3001)
    lam = np.column_stack([50 * np.sin(0.2 * t), 50 * (np.cos(0.2 * t) - 1), -0.3 * t])
    u = np.column_stack([10 * np.cos(0.2 * t), -10 * np.sin(0.2 * t), np.full_like(t, -0.3)])
    rho0, vc = np.array([0.0, 0.0, 50.0]), np.array([0.2, 0.3, -0.1])
    rho = rho0 + lam + np.outer(t, vc)
    return t, lam, u, rho


def run_twin_ekf(displacement):
    """The EKF of Table 4.2 started at the twin rho0' = (0, 0, -50), v_c' = (0.2, 0.3, 0.7)."""
    t, lam, u, rho = rt14_truth()
    ranges = np.linalg.norm(rho, axis=1)
    q = 1e-4 * np.diag([1.0, 1.0, 1.0, 0.1, 0.1, 0.1])
    ekf = NavEkf(q, 1.0, 0.1, displacement)
    p0 = np.diag([1e2, 1e2, 1e2, 0.1, 0.1, 0.1])
    upd = ekf.update(
        Estimate(0.0, [0.0, 0.0, -50.0, 0.2, 0.3, 0.7], p0), Measurement(0.0, ranges[0])
    )
    innovations = [abs(upd.innovation[0])]
    for k in range(1, t.size):
        step_input = lam[k] - lam[k - 1] if displacement else u[k - 1]
        upd = ekf.step(upd.estimate, Measurement(t[k], ranges[k]), u=step_input)
        innovations.append(abs(upd.innovation[0]))
    return np.array(innovations), upd.estimate, rho[-1]


def test_rt9_twin_has_identical_ranges():
    """Spec 04 RT-9: with u_z = -0.3 the twin p0' = (0, 0, -100), v_c' = (0.2, 0.3, 0.7) has the
    truth's noise-free ranges to 1e-9 relative on [0, 300] s."""
    t, lam, _, rho = rt14_truth()
    twin = np.array([0.0, 0.0, -100.0]) - np.array([0.0, 0.0, -50.0]) + lam
    twin = twin + np.outer(t, [0.2, 0.3, 0.7])
    r, r_twin = np.linalg.norm(rho, axis=1), np.linalg.norm(twin, axis=1)
    np.testing.assert_allclose(r_twin, r, rtol=1e-9)


def test_rt14_negative_control_exact_increments():
    """Spec 04 RT-14: fed exact Delta-lambda, the EKF started at the twin keeps |innovation| below
    1e-6 m all run (reference 2e-13) and ends on the twin, 140 m from the truth (1e-6 m)."""
    innovations, est, rho_end = run_twin_ekf(displacement=True)
    assert innovations.max() < 1e-6
    assert np.linalg.norm(est.mean[:3] - rho_end) == pytest.approx(140.0, abs=1e-6)


def test_rt14_negative_control_zero_order_hold():
    """Spec 04 RT-14: with the ZOH of sampled u, |innovation| < 1e-2 m (reference 1.0e-3)."""
    innovations, _, _ = run_twin_ekf(displacement=False)
    assert innovations.max() < 1e-2
