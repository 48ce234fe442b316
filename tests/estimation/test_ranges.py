"""Range, Jacobians, squared-range signals: spec 04 (4.5), (S1), (4.51); spec 05 (5.12)."""

import numpy as np
import pytest

from etcsim.estimation.ranges import (
    range_difference_signal,
    range_jacobian,
    range_state_jacobian,
    slant_range,
    squared_range_signal,
)


def central_difference(f, x, h=1e-6):
    """Gradient of scalar f at x by central differences (error about h^2 f''' + eps f / h)."""
    out = np.empty_like(x)
    for i in range(x.size):
        e = np.zeros_like(x)
        e[i] = h
        out[i] = (f(x + e) - f(x - e)) / (2 * h)
    return out


def test_range_of_a_3_4_5_triangle_and_its_depth_offset():
    """r = 5 for a 3-4 offset; dz = 12 gives 13 (spec 05 (5.12)); dz = 0 is the plain range."""
    assert slant_range([0.0, 0.0], [3.0, 4.0]) == 5.0
    assert slant_range([0.0, 0.0], [3.0, 4.0], depth_offset=12.0) == 13.0
    assert slant_range([1.0, 2.0, 3.0], [1.0, 2.0, 3.0]) == 0.0


@pytest.mark.parametrize(("dim", "dz"), [(2, 0.0), (3, 0.0), (2, 7.5)], ids=["2d", "3d", "depth"])
def test_range_jacobian_matches_central_differences(rng, dim, dz):
    """dr/dq = (q - p)^T / r agrees with central differences to 1e-7 at ranges of 10-100 m."""
    for _ in range(10):
        p, q = rng.uniform(-50, 50, dim), rng.uniform(-50, 50, dim)
        numeric = central_difference(lambda x, p=p: slant_range(p, x, dz), q)
        np.testing.assert_allclose(range_jacobian(p, q, dz), numeric, atol=1e-7)


@pytest.mark.parametrize(("dim", "degree"), [(2, 1), (3, 1), (2, 2), (3, 2)])
def test_state_jacobian_is_the_padded_gradient(rng, dim, degree):
    """H over the full CV/CA state x = (q, v, a) equals central differences of r(x), to 1e-7;
    only the position block is nonzero (spec 04 §7.1-§7.2)."""
    p = rng.uniform(-50, 50, dim)
    x = rng.uniform(-50, 50, (degree + 1) * dim)
    numeric = central_difference(lambda z: slant_range(p, z[:dim]), x)
    row = range_state_jacobian(p, x, dim)
    assert row.shape == (1, x.size)
    np.testing.assert_allclose(row[0], numeric, atol=1e-7)
    assert not row[0, dim:].any()


def test_functions_broadcast_over_samples(rng):
    """Arrays (N, n) give per-row results equal to the row-by-row values (exactly)."""
    p, q = rng.standard_normal((7, 3)) * 10, rng.standard_normal((7, 3)) * 10
    dz = rng.uniform(0, 5, 7)
    r = slant_range(p, q, dz)
    jac = range_jacobian(p, q, dz)
    assert r.shape == (7,) and jac.shape == (7, 3)
    for k in range(7):
        assert r[k] == slant_range(p[k], q[k], dz[k])
        np.testing.assert_array_equal(jac[k], range_jacobian(p[k], q[k], dz[k]))


def test_range_jacobian_is_refused_at_zero_range():
    with pytest.raises(ValueError, match="undefined at zero range"):
        range_jacobian([1.0, 2.0], [1.0, 2.0])


def test_state_jacobian_needs_a_stack_of_positions():
    with pytest.raises(ValueError, match=r"state of shape \(5,\) is not a stack of 2-vectors"):
        range_state_jacobian([0.0, 0.0], np.ones(5), 2)


def test_squared_range_identity_s1(rng):
    """(S1): r^2 - ||p||^2 = ||q||^2 - 2 p^T q, to 1e-12 of max r^2."""
    p, q = rng.uniform(-300, 300, (50, 3)), rng.uniform(-300, 300, (50, 3))
    r = slant_range(p, q)
    y = squared_range_signal(r, p)
    expected = np.sum(q * q, axis=1) - 2 * np.sum(p * q, axis=1)
    np.testing.assert_allclose(y, expected, rtol=0, atol=1e-12 * np.max(r**2))


def test_range_difference_identity_4_51(rng):
    """(4.51), case A of spec 04 §5: y = r1^2 - r2^2 + ||p2||^2 - ||p1||^2 = 2 d^T q with
    d = p2 - p1 (the corrected factor 2), to 1e-12 of max r^2."""
    p1, p2 = rng.uniform(-100, 100, (50, 2)), rng.uniform(-100, 100, (50, 2))
    q = np.array([20.0, 30.0])
    r1, r2 = slant_range(p1, q), slant_range(p2, q)
    y = range_difference_signal(r1, r2, p1, p2)
    scale = max(np.max(r1**2), np.max(r2**2))
    np.testing.assert_allclose(y, 2 * (p2 - p1) @ q, rtol=0, atol=1e-12 * scale)
