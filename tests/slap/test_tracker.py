"""The tracker model (spec 05 §2.1): one right-hand side for numpy and CasADi, RK4, limits."""

import math

import casadi as ca
import numpy as np
import pytest

from etcsim.slap.tracker import TrackerLimits, propagate, rhs, rk4

STATES = [
    ([-50.0, -50.0, math.pi / 4, 1.0, 0.0], [0.1, -0.01]),
    ([3.0, -2.0, -2.5, 3.7, 0.15], [-0.07, 0.004]),
    ([0.0, 0.0, 10.0, 0.0, -0.2], [0.0, 0.01]),
]


@pytest.mark.parametrize(("z", "m"), STATES, ids=["sim1", "turning", "at-rest"])
def test_numpy_and_casadi_forms_agree(z, m):
    """rhs and the OCP's g_d (RK4, 4 substeps) give the same numbers in numpy and CasADi."""
    zs, ms = ca.SX.sym("z", 5), ca.SX.sym("m", 2)
    f = ca.Function("f", [zs, ms], [rhs(zs, ms), rk4(zs, ms, 2.0, 4)])
    f_rhs, f_step = (np.asarray(v).ravel() for v in f(z, m))
    np.testing.assert_allclose(f_rhs, rhs(np.array(z), np.array(m)), rtol=0, atol=1e-12)
    np.testing.assert_allclose(f_step, rk4(z, m, 2.0, 4), rtol=0, atol=1e-12)


@pytest.mark.parametrize(("z", "m"), STATES, ids=["sim1", "turning", "at-rest"])
def test_speed_and_course_rate_change_linearly(z, m):
    """With m held, v(t) = v0 + a_v t and r(t) = r0 + a_r t exactly (to rounding)."""
    for dt in (0.05, 2.0, 7.3):
        end = propagate(z, m, dt)
        assert end[3] == pytest.approx(z[3] + m[0] * dt, abs=1e-12)
        assert end[4] == pytest.approx(z[4] + m[1] * dt, abs=1e-12)
        step = rk4(z, m, dt, 4)
        assert step[3] == pytest.approx(z[3] + m[0] * dt, abs=1e-12)
        assert step[4] == pytest.approx(z[4] + m[1] * dt, abs=1e-12)


def test_straight_line_has_the_closed_form():
    """r = a_r = 0: p(t) = p0 + (v0 t + a_v t^2 / 2) [cos chi, sin chi]; RK4 is exact here."""
    chi, v0, a = 0.7, 1.5, 0.08
    z0 = np.array([-50.0, 20.0, chi, v0, 0.0])
    for dt in (0.1, 2.0, 13.0):
        s = v0 * dt + 0.5 * a * dt**2
        expected = [z0[0] + s * math.cos(chi), z0[1] + s * math.sin(chi), chi, v0 + a * dt, 0.0]
        np.testing.assert_allclose(propagate(z0, [a, 0.0], dt), expected, rtol=0, atol=1e-11)
        np.testing.assert_allclose(rk4(z0, [a, 0.0], dt, 1), expected, rtol=0, atol=1e-11)


def test_constant_turn_follows_the_circle():
    """a = 0, r constant: the circle of radius v / r, to RK4 accuracy at step 0.1 s (1e-10 m)."""
    x0, y0, chi0, v, r, t = 1.0, 2.0, 0.3, 2.0, 0.2, 20.0
    end = propagate([x0, y0, chi0, v, r], [0.0, 0.0], t)
    expected_x = x0 + v / r * (math.sin(chi0 + r * t) - math.sin(chi0))
    expected_y = y0 - v / r * (math.cos(chi0 + r * t) - math.cos(chi0))
    np.testing.assert_allclose(end[:3], [expected_x, expected_y, chi0 + r * t], atol=1e-10)


def test_propagate_uses_steps_no_longer_than_max_step():
    """propagate over 2 s with max_step 0.1 is 20 RK4 steps; zero duration is the identity."""
    z, m = STATES[1]
    np.testing.assert_array_equal(propagate(z, m, 2.0), rk4(z, m, 2.0, 20))
    np.testing.assert_array_equal(propagate(z, m, 0.25, max_step=0.1), rk4(z, m, 0.25, 3))
    np.testing.assert_array_equal(propagate(z, m, 0.0), z)


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: propagate(STATES[0][0], STATES[0][1], -1.0), "`dt` must be non-negative"),
        (lambda: propagate(STATES[0][0], STATES[0][1], 1.0, 0.0), "`max_step` must be positive"),
        (lambda: rk4(STATES[0][0], STATES[0][1], 1.0, 0), "`substeps` must be at least 1"),
    ],
    ids=["negative-dt", "zero-step", "zero-substeps"],
)
def test_bad_arguments_raise(call, match):
    """Invalid durations and step counts raise ValueError naming the argument."""
    with pytest.raises(ValueError, match=match):
        call()


def test_default_limits_are_table_5_1_and_feasible():
    """The defaults are v in [0, 4], r in [-0.2, 0.2], a_v in [-0.1, 0.1], a_r in [-0.01, 0.01]."""
    lim = TrackerLimits()
    assert (lim.v_min, lim.v_max, lim.r_min, lim.r_max) == (0.0, 4.0, -0.2, 0.2)
    assert (lim.a_v_min, lim.a_v_max, lim.a_r_min, lim.a_r_max) == (-0.1, 0.1, -0.01, 0.01)
    assert lim.check() == []


@pytest.mark.parametrize(
    ("changes", "key"),
    [
        ({"v_min": 5.0}, "v_max"),
        ({"v_min": -1.0}, "v_min"),
        ({"r_min": 0.2}, "r_max"),
        ({"a_v_max": -0.2}, "a_v_max"),
        ({"a_r_min": 0.001}, "a_r_max"),
        ({"a_v_min": 0.01, "a_v_max": 0.1}, "a_v_max"),
        ({"a_v_max": 0.0}, "a_v_max"),
    ],
    ids=[
        "v-crossed",
        "v-negative",
        "r-empty",
        "a_v-crossed",
        "a_r-excludes-0",
        "a_v-excludes-0",
        "a_v-cannot-speed-up",
    ],
)
def test_infeasible_limits_are_reported(changes, key):
    """check() names the offending key of an infeasible box."""
    problems = TrackerLimits(**changes).check()
    assert key in [k for k, _ in problems], problems
