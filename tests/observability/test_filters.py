"""The four range filters of spec 04 §7 against exact models and independent computations."""

import numpy as np
import pytest
from scipy.linalg import expm

from etcsim.estimation.gaussian import Estimate
from etcsim.estimation.kalman import Measurement
from etcsim.estimation.trajectories import EXAMPLE1_TRACKER, EXAMPLE2_LAMBDA
from etcsim.observability.filters import NavEKF, NavLTVKF, RangeEKF, RangeLTVKF

Q0, V0 = np.array([30.0, -40.0]), np.array([0.25, 0.3])
S = np.array([0.0, 0.0, -50.0])
RHO0, VC = np.array([0.0, 0.0, 0.0]) - S, np.array([0.2, 0.3, -0.1])


@pytest.mark.parametrize("model", ["const_velocity", "const_accel"])
def test_ltv_transition_is_the_matrix_exponential(model):
    """Phi(dt) of the nilpotent A (4.32) equals expm(A dt), and Phi(a) Phi(b) = Phi(a + b)."""
    m = {"const_velocity": 7, "const_accel": 11}[model]
    kf = RangeLTVKF(model, 2, np.eye(m), 1.0, 0.0, 0.1)
    for dt in (0.1, 3.7, 400.0):
        assert np.allclose(kf._transition(dt), expm(kf.a * dt), rtol=1e-13, atol=1e-9)
    assert np.allclose(kf._transition(1.5) @ kf._transition(2.5), kf._transition(4.0), rtol=1e-13)


def test_ltv_pseudo_measurement_of_the_propagated_lift_is_exact():
    """RT-3 at filter level: C(t) Phi(t) f(x0) = r^2 - ||p||^2 for a constant-velocity target."""
    m = 7
    kf = RangeLTVKF("const_velocity", 2, np.zeros((m, m)), 100.0, 0.0, 0.1)
    z0 = kf.prior(np.concatenate([Q0, V0]), np.eye(m)).mean
    for t in (0.0, 13.1, 250.0):
        p = EXAMPLE1_TRACKER.position(t)
        r = np.linalg.norm(p - (Q0 + t * V0))
        y = kf.measurement(t, r, p)
        row = kf._measurement_matrix(None, y)
        assert (row @ kf._transition(t) @ z0)[0] == pytest.approx(y.value[0], rel=1e-12)
        assert np.allclose(kf.position(Estimate(t, kf._transition(t) @ z0, np.eye(m))), Q0 + t * V0)


def _target_filters(q_ekf, q_kf):
    ekf = RangeEKF("const_velocity", 2, np.eye(4) * q_ekf, 1e-2, 0.1)
    kf = RangeLTVKF("const_velocity", 2, np.eye(7) * q_kf, 1.0, 0.0, 0.1)
    return ekf, kf


def _target_run(filters, priors, times):
    """Both filters on exact ranges from the Example-1 tracker to q(t) = Q0 + t V0."""
    est = list(priors)
    innovations = [[], []]
    for t in times:
        p = EXAMPLE1_TRACKER.position(t)
        r = np.linalg.norm(p - (Q0 + t * V0))
        for k, filt in enumerate(filters):
            update = filt.step(est[k], filt.measurement(t, r, p))
            assert update.applied
            est[k] = update.estimate
            innovations[k].append(abs(update.innovation[0]))
    return est, [max(i) for i in innovations]


def test_filters_started_at_the_truth_stay_there():
    """Exact ranges of a constant-velocity target: the innovations stay at rounding level."""
    ekf, kf = _target_filters(1e-6, 1e-10)
    x0 = np.concatenate([Q0, V0])
    priors = (ekf.prior(0.0, x0, np.eye(4)), kf.prior(x0, np.eye(7)))
    _, innovation = _target_run((ekf, kf), priors, np.arange(0.0, 100.0, 0.1))
    assert innovation[0] < 1e-10  # m
    assert innovation[1] < 1e-7  # m^2, on r^2 of about 1e4 to 1e5


def test_filters_recover_a_constant_velocity_target():
    """Exact ranges, a prior 14 m off: both filters converge to the truth (Thm 4.2, 4.3)."""
    ekf, kf = _target_filters(1e-6, 1e-10)
    x0 = [20.0, -30.0, 0.0, 0.0]
    priors = (
        ekf.prior(0.0, x0, np.diag([1e3, 1e3, 1.0, 1.0])),
        kf.prior(x0, np.diag([1e6, 1e4, 1.0, 1e4, 1e4, 1.0, 1.0])),
    )
    times = np.arange(0.0, 200.0, 0.1)
    (est_e, est_k), _ = _target_run((ekf, kf), priors, times)
    q_end = Q0 + times[-1] * V0
    assert np.linalg.norm(ekf.position(est_e) - q_end) < 1e-3
    assert np.linalg.norm(ekf.velocity(est_e) - V0) < 1e-4
    assert np.linalg.norm(kf.position(est_k) - q_end) < 1e-4
    assert np.linalg.norm(kf.velocity(est_k) - V0) < 1e-6


def test_navigation_input_conventions_agree():
    """A velocity u held over dt and the increment u dt predict the same estimate (§7.2)."""
    u, dt = np.array([1.0, -2.0, 0.5]), 0.1
    for cls, args in ((NavEKF, ()), (NavLTVKF, (0.0,))):
        n = 6 if cls is NavEKF else 9
        held = cls(S, np.eye(n) * 1e-4, 1.0, *args, 0.1, increments="velocity")
        step = cls(S, np.eye(n) * 1e-4, 1.0, *args, 0.1, increments="displacement")
        est = Estimate(0.0, np.arange(n, dtype=float), np.eye(n))
        a, b = held.predict(est, dt, u), step.predict(est, dt, u * dt)
        assert np.allclose(a.mean, b.mean, rtol=1e-14) and np.allclose(a.cov, b.cov)


def test_navigation_filters_recover_position_and_current():
    """Exact increments and ranges of Example 2: both navigation filters converge (Thm 4.9/4.10)."""
    times = np.arange(0.0, 150.0, 0.1)
    p = lambda t: RHO0 + S + EXAMPLE2_LAMBDA.position(t) + t * VC  # noqa: E731
    ekf = NavEKF(S, np.eye(6) * 1e-6, 1e-2, 0.1, increments="displacement")
    kf = NavLTVKF(S, np.eye(9) * 1e-8, 1.0, 0.0, 0.1, increments="displacement")
    prior = ([10.0, -15.0, 5.0], [0.1, -0.1, 0.1])
    est_e = ekf.prior(0.0, *prior, np.diag([1e2] * 3 + [0.1] * 3))
    est_k = kf.prior(*prior, np.diag([1e6, 1e2, 1e-2] + [1e2] * 3 + [1e-2] * 3))
    t_old = 0.0
    for t in times:
        lam = EXAMPLE2_LAMBDA.position(t)
        r = np.linalg.norm(p(t) - S)
        dlam = lam - EXAMPLE2_LAMBDA.position(t_old) if t > 0 else None
        est_e = ekf.step(est_e, ekf.measurement(t, r), dlam).estimate
        est_k = kf.step(est_k, kf.measurement(t, r, lam), dlam).estimate
        t_old = t
    for filt, est, tol in ((ekf, est_e, 1e-2), (kf, est_k, 1e-3)):
        assert np.linalg.norm(filt.position(est) - p(times[-1])) < tol
        assert np.linalg.norm(filt.current(est) - VC) < tol / 10


def test_an_older_measurement_is_refused_and_the_guard_skips_zero_range():
    """§7.5: a sample older than the estimate is late; §7.1: no update on the target itself."""
    ekf = RangeEKF("const_velocity", 2, np.eye(4) * 1e-4, 1.0, 0.1)
    est = ekf.prior(1.0, [1.0, 2.0, 0.0, 0.0], np.eye(4))
    late = ekf.step(est, ekf.measurement(0.5, 3.0, np.zeros(2)))
    assert late.status == "late" and late.estimate is est
    on_target = ekf.update(est, ekf.measurement(1.0, 0.0, np.array([1.0, 2.0])))
    assert on_target.status == "degenerate"


@pytest.mark.parametrize(
    ("build", "message"),
    [
        (lambda: RangeEKF("known_velocity", 2, np.eye(2), 1.0, 0.1), "`model` must be one of"),
        (
            lambda: RangeEKF("const_velocity", 2, np.eye(3), 1.0, 0.1),
            r"`Q` must have shape \(4, 4\)",
        ),
        (lambda: RangeLTVKF("fixed", 2, np.eye(3), 0.0, 0.0, 0.1), "`R` must be > 0"),
        (lambda: NavEKF([0.0], np.eye(2), 1.0, 0.1), "beacon `s` must be a 2- or 3-vector"),
        (lambda: NavEKF(S, np.eye(6), 1.0, 0.1, "zoh"), "`increments` must be"),
        (lambda: RangeEKF("fixed", 2, np.eye(2), 1.0, 0.0), "`ts_nominal` must be > 0"),
    ],
)
def test_bad_arguments_name_the_argument(build, message):
    with pytest.raises(ValueError, match=message):
        build()


def test_measurement_known_signals():
    """The LTV filters' measurements carry p_m (targets) and lambda (navigation) as known."""
    kf = RangeLTVKF("fixed", 2, np.eye(3), 1.0, 0.0, 0.1)
    y = kf.measurement(2.0, 5.0, [3.0, 4.0])
    assert isinstance(y, Measurement) and y.value[0] == 0.0 and np.array_equal(y.known, [3, 4])
    nav = NavLTVKF(S, np.eye(9), 1.0, 0.0, 0.1)
    y = nav.measurement(2.0, 5.0, [3.0, 4.0, 0.0])
    assert y.value[0] == 50.0


@pytest.mark.parametrize(
    ("model", "x0", "p0_ekf", "p0_kf"),
    [
        ("fixed", [30.0, -40.0], [1e2, 1e2], [1e6, 1e2, 1e2]),
        (
            "const_accel",
            [30.0, -40.0, 0.25, 0.3, -2e-3, 1e-3],
            [1e2, 1e2, 1.0, 1.0, 1e-4, 1e-4],
            [1e6, 1e4, 1e2, 1.0, 1e-2, 1e2, 1e2, 1.0, 1.0, 1e-4, 1e-4],
        ),
    ],
)
def test_fixed_and_accelerating_targets(model, x0, p0_ekf, p0_kf):
    """Models A and C: started at the truth the innovations vanish; from a prior 5 m off, on
    exact ranges, the EKF converges and the KF-LTV without process noise (recursive least
    squares on the linear model) recovers the truth (Thm 4.1, 4.4, 4.5)."""
    x0 = np.array(x0)
    blocks = x0.reshape(-1, 2)

    def truth(t):
        return sum(b * t**j / (1, 1, 2)[j] for j, b in enumerate(blocks))

    ekf = RangeEKF(model, 2, np.eye(x0.size) * 1e-9, 1e-2, 0.1)
    kf = RangeLTVKF(model, 2, np.zeros((len(p0_kf), len(p0_kf))), 1.0, 0.0, 0.1)
    times = np.arange(0.0, 300.0, 0.2)
    off = x0 + np.concatenate([[3.0, 4.0], np.zeros(x0.size - 2)])
    for start, tol in ((x0, (1e-7, 1e-7)), (off, (1e-2, 1e-3))):
        est = [ekf.prior(0.0, start, np.diag(p0_ekf)), kf.prior(start, np.diag(p0_kf))]
        for t in times:
            p = EXAMPLE1_TRACKER.position(t)
            r = np.linalg.norm(p - truth(t))
            est = [
                f.step(e, f.measurement(t, r, p)).estimate
                for f, e in zip((ekf, kf), est, strict=True)
            ]
        for f, e, bound in zip((ekf, kf), est, tol, strict=True):
            assert np.linalg.norm(f.position(e) - truth(times[-1])) < bound
