"""The moving-mirror test (spec 04 §4.5, §6.3, §8.3): the mirrors of RT-4 to RT-7, RT-9 and
RT-10, whose twins have noise-free ranges equal to the truth's to 1e-9 relative."""

import numpy as np
import pytest

from etcsim.estimation import Cycloid, ExpressionPath, Helix, slant_range
from etcsim.observability import mirror_test, model_ranges, normalized_gramian_svd


def grid(tf, ts=0.1):
    """Samples of [0, tf] every ts seconds."""
    return np.linspace(0.0, tf, round(tf / ts) + 1)


def sampled(tf, *components):
    """Times and positions of an `ExpressionPath` on [0, tf]."""
    t = grid(tf)
    return t, ExpressionPath(components=components).position(t)


def assert_same_ranges(model, t, paths, x0, twin):
    """Noise-free ranges of x0 and its twin agree to 1e-9 relative, for every tracker."""
    assert not np.allclose(twin, x0)
    for p in paths:
        r, r_twin = model_ranges(model, t, p, x0), model_ranges(model, t, p, twin)
        assert np.max(np.abs(r - r_twin)) <= 1e-9 * np.max(r)


def assert_axis(e, axis):
    """e is +-axis to 1e-9."""
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    assert abs(abs(e @ axis) - 1.0) < 1e-9


def test_rt4_horizontal_circle_twin_is_the_reflection_across_its_plane():
    """RT-4: a planar 3-D path at z = 5 mirrors q across z = 5 (c0 = 5), fixed target."""
    t = grid(100.0)
    p = Helix(rx=50.0, ry=50.0, rz=0.0, w1=0.1, w2=0.1, offset=(0.0, 0.0, 5.0)).position(t)
    result = mirror_test(t, [p], 0)
    assert result.found and result.mu < 1e-20
    assert_axis(result.e, [0, 0, 1])
    q = np.array([10.0, -20.0, 30.0])
    np.testing.assert_allclose(result.twin_fn(q), [10.0, -20.0, -20.0], atol=1e-9)
    assert_same_ranges("fixed", t, [p], q, result.twin_fn(q))


@pytest.mark.parametrize(
    "components", [("2*t + 1", "-t"), ("t**2", "3*t**2")], ids=["[2t+1,-t]", "[t^2,3t^2]"]
)
def test_rt5_straight_lines_have_a_mirror(rng, components):
    """RT-5: a straight line, at any speed profile, mirrors a constant-velocity target."""
    t, p = sampled(100.0, *components)
    result = mirror_test(t, [p], 1)
    assert result.found
    x0 = np.concatenate([rng.normal(0, 30, 2), rng.normal(0, 1, 2)])
    assert_same_ranges("const_velocity", t, [p], x0, result.twin_fn(x0))


def test_rt5_constant_velocity_component_mirrors_along_x():
    """RT-5: [3t+1, sin t] has e = +-e_x, pi = 1 + 3 delta; (3, -4, 0.5, 0.2) has the twin
    (-1, -4, 5.5, 0.2) with identical ranges (t in [0, 20])."""
    t, p = sampled(20.0, "3*t + 1", "sin(t)")
    result = mirror_test(t, [p], 1)
    assert result.found
    assert_axis(result.e, [1, 0])
    np.testing.assert_allclose(result.coeffs * np.sign(result.e[0]), [1.0, 3.0], atol=1e-9)
    x0 = np.array([3.0, -4.0, 0.5, 0.2])
    np.testing.assert_allclose(result.twin_fn(x0), [-1.0, -4.0, 5.5, 0.2], atol=1e-9)
    assert_same_ranges("const_velocity", t, [p], x0, result.twin_fn(x0))


def test_rt5_gap_example_has_no_mirror():
    """RT-5: [t^2/10, sin t] has no constant-velocity mirror, mu ~ 0.0625 (the Gramian is
    singular nonetheless: the gap of §4.5)."""
    t, p = sampled(100.0, "t**2/10", "sin(t)")
    result = mirror_test(t, [p], 1)
    assert not result.found and result.twin_fn is None
    assert result.mu == pytest.approx(0.0625, rel=0.05)


def test_rt5_circle_has_no_mirror():
    """A circle moves along no direction at constant velocity: mu is of order 1."""
    t = grid(100.0)
    assert mirror_test(t, [Cycloid(rx=50.0, ry=50.0, omega=0.1).position(t)], 1).mu > 0.5


def test_rt6_pure_helix_twin_in_z():
    """RT-6: the pure helix [5 sin t, 5 cos t, 0.5t] on [0, 20] mirrors in z:
    (3, -4, 2, 0.5, 0.2, -0.1) has the twin (3, -4, -2, 0.5, 0.2, 1.1)."""
    t = grid(20.0)
    p = Helix(rx=5.0, ry=5.0, rz=0.0, w1=1.0, w2=1.0, cz=0.5).position(t)
    result = mirror_test(t, [p], 1)
    assert result.found
    assert_axis(result.e, [0, 0, 1])
    x0 = np.array([3.0, -4.0, 2.0, 0.5, 0.2, -0.1])
    np.testing.assert_allclose(result.twin_fn(x0), [3.0, -4.0, -2.0, 0.5, 0.2, 1.1], atol=1e-9)
    assert_same_ranges("const_velocity", t, [p], x0, result.twin_fn(x0))


@pytest.mark.parametrize(
    ("helix", "axis"),
    [
        (Helix(rx=50.0, ry=50.0, rz=0.0, w1=0.1, w2=0.1, cz=0.5), [0, 0, 1]),
        (Helix(rx=50.0, ry=50.0, rz=10.0, w1=0.1, w2=0.1, cx=0.2, cz=0.5), [1, 0, -5]),
    ],
    ids=["pure helix", "w2=w1"],
)
def test_rt6_helix_mirror_directions(rng, helix, axis):
    """RT-6: the pure helix mirrors along e_z; with w2 = w1, e is proportional to (1, 0, -5)."""
    t = grid(100.0)
    p = helix.position(t)
    result = mirror_test(t, [p], 1)
    assert result.found
    assert_axis(result.e, axis)
    x0 = np.concatenate([rng.normal(0, 30, 3), rng.normal(0, 1, 3)])
    assert_same_ranges("const_velocity", t, [p], x0, result.twin_fn(x0))


def test_rt7_quadratic_component_mirrors_a_constant_acceleration_target(rng):
    """RT-7: [t^2/10, sin t] has e = +-e_x with pi = delta^2 / 10 for model C (k = 2), so the
    twin acceleration is a' = a - 2e(e^T a - 2 c2)."""
    t, p = sampled(100.0, "t**2/10", "sin(t)")
    result = mirror_test(t, [p], 2)
    assert result.found
    assert_axis(result.e, [1, 0])
    np.testing.assert_allclose(result.coeffs * np.sign(result.e[0]), [0, 0, 0.1], atol=1e-9)
    x0 = np.concatenate([rng.normal(0, 30, 2), rng.normal(0, 1, 2), rng.normal(0, 0.01, 2)])
    assert_same_ranges("const_accel", t, [p], x0, result.twin_fn(x0))


def test_rt9_navigation_twin():
    """RT-9: Example 2 with u_z = -0.3 (e = e_z, beta = -0.3) has the twin p0' = (0, 0, -100),
    v_c' = (0.2, 0.3, 0.7) of p0 = 0, v_c = (0.2, 0.3, -0.1) (beacon (0, 0, -50)), §6.3."""
    t, lam = sampled(300.0, "50*sin(0.2*t)", "50*(cos(0.2*t) - 1)", "-0.3*t")
    beacon = np.array([0.0, 0.0, -50.0])
    result = mirror_test(t, [lam], 1, navigation=True)
    assert result.found
    assert_axis(result.e, [0, 0, 1])
    np.testing.assert_allclose(result.coeffs * np.sign(result.e[2]), [0.0, -0.3], atol=1e-12)
    x0 = np.concatenate([np.zeros(3) - beacon, [0.2, 0.3, -0.1]])  # (rho0, v_c)
    twin = result.twin_fn(x0)
    np.testing.assert_allclose(twin[:3] + beacon, [0.0, 0.0, -100.0], atol=1e-9)
    np.testing.assert_allclose(twin[3:], [0.2, 0.3, 0.7], atol=1e-12)
    assert_same_ranges("nav_current", t, [lam], x0, twin)


def test_rt10_parallel_tracker_counterexample():
    """RT-10 (Fig. 4.1): a tracker accelerating along the target's line, p = (t + 0.05t^3/3, 0),
    and the virtual target (t, -20) have ranges equal to those of q = (0, 20) + t (1, 0) to 1e-9;
    the B Gramian is rank deficient and the mirror test finds the virtual target."""
    t, p = sampled(50.0, "t + 0.05*t**3/3", "0*t")
    q, q_virtual = np.column_stack([t, 20 + 0 * t]), np.column_stack([t, -20 + 0 * t])
    r = slant_range(p, q)
    assert np.max(np.abs(r - slant_range(p, q_virtual))) <= 1e-9 * r.max()
    assert normalized_gramian_svd("const_velocity", t, [p]).rank < 7
    result = mirror_test(t, [p], 1)
    assert result.found
    np.testing.assert_allclose(result.twin_fn([0, 20, 1, 0]), [0, -20, 1, 0], atol=1e-9)


def test_a_mirror_common_to_two_trackers_fools_both():
    """§5: trackers on one line (tracker 2 parked on it) share a mirror; the twin target has
    the same range to both."""
    t, p1 = sampled(100.0, "10 + 2*t", "5 + t")
    p2 = np.zeros_like(p1)
    result = mirror_test(t, [p1, p2], 0)
    assert result.found
    assert_axis(result.e, [1, -2])
    assert_same_ranges("fixed", t, [p1, p2], np.array([20.0, 30.0]), result.twin_fn([20, 30]))


def test_a_rigid_formation_on_a_circle_has_no_common_mirror():
    """RT-8: the rigid formation p2 = p1 + (20, 0) on a circle shares no hyperplane."""
    t = grid(100.0)
    p1 = Cycloid(rx=50.0, ry=50.0, omega=0.1).position(t)
    assert not mirror_test(t, [p1, p1 + [20.0, 0.0]], 0).found


def test_twin_checks_the_state_shape():
    """twin_fn(x0) refuses a state of the wrong size, naming `x0`."""
    t, p = sampled(20.0, "3*t + 1", "sin(t)")
    with pytest.raises(ValueError, match=r"`x0` must have shape \(4,\)"):
        mirror_test(t, [p], 1).twin_fn([1.0, 2.0])
    with pytest.raises(ValueError, match="`degree` must be 0, 1 or 2"):
        mirror_test(t, [p], 3)
