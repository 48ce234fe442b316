"""Bayesian FIM of ranges, closed forms, bounds and ideal geometries: spec 05 §3-§4, §7.1 T1-T14.

sigma = 0.5 m and T_s = 2 s throughout (each range carries 1 / sigma^2 = 4); d_max = 100 m where
depths enter. Tolerances are relative to the largest entry of the reference, 1e-9 unless stated.
T13 (relaxed barrier) belongs to the OCP's tests.
"""

import math

import numpy as np
import pytest

from etcsim.estimation.fim import (
    GEOMETRY_RTOL,
    attains_bound_a,
    attains_bound_b,
    bound_a,
    bound_b,
    depth_ratio,
    direction_cosines,
    fim_a,
    fim_b,
    fim_closed_a,
    fim_closed_b,
    fim_step_linear,
    geometry_residual_a,
    geometry_residual_b,
    horizontal_radius,
    joint_log_det,
    measurement_lags,
    omega,
)
from etcsim.estimation.motion import transition
from etcsim.estimation.ranges import range_jacobian

SIGMA = 0.5
TS = 2.0
D_MAX = 100.0
A_B = transition(TS, 2, 1)
NO_PRIOR_A = np.zeros((2, 2))
NO_PRIOR_B = np.zeros((4, 4))


def assert_close(actual, expected, rtol=1e-9):
    """Entrywise |actual - expected| <= rtol max|expected| (relative to the reference's scale)."""
    expected = np.asarray(expected, dtype=float)
    scale = float(np.max(np.abs(expected))) if expected.size else 1.0
    np.testing.assert_allclose(actual, expected, rtol=rtol, atol=rtol * scale)


def orbit(steps, k, radius, gamma0=0.0, direction=1, velocity=(0.0, 0.0), start=(0.0, 0.0)):
    """One tracker circling a target moving at constant `velocity`: gamma_n = gamma0 + w n,
    w = direction 2 pi / steps, n = 1..k. Returns p_trk (1, k, 2) and q_tgt (k, 2)."""
    n = np.arange(1, k + 1)
    q_tgt = np.asarray(start) + np.outer(n * TS, velocity)
    gamma = gamma0 + direction * 2.0 * np.pi / steps * n
    p_trk = q_tgt + radius * np.stack([np.cos(gamma), np.sin(gamma)], axis=-1)
    return p_trk[None], q_tgt


def fixed_bearings(degrees, k, radius=10.0):
    """Static trackers at the given bearings (tracker minus target) around a target at rest at
    the origin, for k instants. Returns p_trk (p, k, 2) and q_tgt (k, 2)."""
    gamma = np.radians(np.asarray(degrees, dtype=float))
    points = radius * np.stack([np.cos(gamma), np.sin(gamma)], axis=-1)
    return np.repeat(points[:, None, :], k, axis=1), np.zeros((k, 2))


def path(points):
    """One tracker at the given relative positions for a target at the origin."""
    p = np.asarray(points, dtype=float)
    return p[None], np.zeros_like(p)


# --- §3.4 and §3.2: one range, one linear step ---------------------------------------------------


def test_omega_is_the_outer_product_of_the_range_gradient(rng):
    """Omega = grad d grad d^T / sigma^2 (the range gradient of ranges.py) and tr = s / sigma^2."""
    p, q = rng.uniform(-80, 80, (6, 2)), rng.uniform(-20, 20, (6, 2))
    dz = rng.uniform(-10, 10, 6)
    grad = range_jacobian(p, q, dz)
    om = omega(p, q, dz, SIGMA)
    assert om.shape == (6, 2, 2)
    assert_close(om, grad[:, :, None] * grad[:, None, :] / SIGMA**2)
    s = np.sum((p - q) ** 2, axis=-1) / (np.sum((p - q) ** 2, axis=-1) + dz**2)
    assert_close(np.trace(om, axis1=-2, axis2=-1), s / SIGMA**2)


def test_linear_step_with_noise_is_eq_5_26(rng):
    """(5.26) by Cholesky solves equals (Q + A I^-1 A^T)^-1 + Omega written with inverses."""
    m = rng.standard_normal((3, 4, 4))
    info = m @ np.swapaxes(m, -1, -2) + 0.5 * np.eye(4)
    n = rng.standard_normal((4, 4))
    q = n @ n.T + 0.1 * np.eye(4)
    om = rng.standard_normal((3, 4, 4))
    om = om @ np.swapaxes(om, -1, -2)
    reference = np.linalg.inv(q + A_B @ np.linalg.inv(info) @ A_B.T) + om
    assert_close(fim_step_linear(info, A_B, om, q), reference)


def test_linear_step_with_zero_noise_is_eq_5_27(rng):
    """(5.26) with Q = 0 equals (5.27) A^-T I A^-1 + Omega, and (5.27) accepts I = 0."""
    m = rng.standard_normal((4, 4))
    info = m @ m.T + np.eye(4)
    om = np.diag([1.0, 2.0, 0.0, 0.0])
    inv_a = np.linalg.inv(A_B)
    reference = inv_a.T @ info @ inv_a + om
    assert_close(fim_step_linear(info, A_B, om), reference)
    assert_close(fim_step_linear(info, A_B, om, np.zeros((4, 4))), reference)
    assert_close(fim_step_linear(NO_PRIOR_B, A_B, om), om)


def test_linear_step_with_noise_refuses_a_singular_information():
    """(5.26) needs I_k^-1: a singular I with Q given is a ValueError that points to (5.27)."""
    with pytest.raises(ValueError, match=r"positive definite `info`.*q=None"):
        fim_step_linear(NO_PRIOR_B, A_B, NO_PRIOR_B, 0.1 * np.eye(4))


# --- T1: closed forms against the recursions -----------------------------------------------------


@pytest.mark.parametrize(("p", "k"), [(1, 1), (1, 7), (2, 4), (3, 9)], ids=str)
def test_t1_closed_forms_equal_the_recursions(p, k):
    """T1: Lemma 5.1 (5.38)-(5.41) equals the recursions of §3.5-§3.6 with I_0 = 0, for random
    trackers, moving targets and depths, broadcast over 5 targets (blocks of shape (5, n, n))."""
    rng = np.random.default_rng(1000 + 10 * p + k)
    p_trk = rng.uniform(-100, 100, (5, p, k, 2))
    q_tgt = np.cumsum(rng.uniform(-3, 3, (5, k, 2)), axis=-2)
    dz = rng.uniform(-20, 20, (5, p))
    a, b = direction_cosines(p_trk, q_tgt, dz)
    tau = measurement_lags(k, TS)
    info_a = fim_a(NO_PRIOR_A, p_trk, q_tgt, dz, SIGMA)
    info_b = fim_b(NO_PRIOR_B, p_trk, q_tgt, dz, SIGMA, TS)
    assert info_a.shape == (5, 2, 2) and info_b.shape == (5, 4, 4)
    for target in range(5):
        assert_close(info_a[target], fim_closed_a(a[target], b[target], SIGMA))
        assert_close(info_b[target], fim_closed_b(a[target], b[target], tau, SIGMA))


def test_t1_recursion_with_a_prior_equals_the_batch_form(rng):
    """§3.6: I_B,k = Phi_k^T I_0 Phi_k + sum_n Phi_(k-n)^T J_n Phi_(k-n), Phi_m = A_B^-m."""
    k = 6
    p_trk, q_tgt = rng.uniform(-60, 60, (2, k, 2)), rng.uniform(-5, 5, (k, 2))
    dz = np.array([3.0, -7.0])
    info0 = np.diag([0.005, 0.005, 2.0, 2.0])

    def phi(m):
        return np.kron([[1.0, -m * TS], [0.0, 1.0]], np.eye(2))

    expected = phi(k).T @ info0 @ phi(k)
    for n in range(1, k + 1):
        j = np.zeros((4, 4))
        j[:2, :2] = omega(p_trk[:, n - 1], q_tgt[n - 1], dz, SIGMA).sum(axis=0)
        expected += phi(k - n).T @ j @ phi(k - n)
    assert_close(fim_b(info0, p_trk, q_tgt, dz, SIGMA, TS), expected)


# --- T2-T8: one target, ideal and degenerate geometries ------------------------------------------


def test_t2_four_orthogonal_ranges():
    """T2: (10,0),(0,10),(-10,0),(0,-10) give I_A = 8 I (det 64 = bound), the B blocks
    G_1 = diag(8,8), -G_D1 = -diag(32,16), G_D2 = diag(160,64), det I_B = 65536 = 0.64 x 102400."""
    p_trk, q_tgt = path([(10, 0), (0, 10), (-10, 0), (0, -10)])
    info_a = fim_a(NO_PRIOR_A, p_trk, q_tgt, 0.0, SIGMA)
    assert_close(info_a, 8.0 * np.eye(2))
    assert_close(np.linalg.det(info_a), 64.0)
    assert_close(bound_a([0.0], 4, SIGMA).det, 64.0)
    info_b = fim_b(NO_PRIOR_B, p_trk, q_tgt, 0.0, SIGMA, TS)
    expected = np.block(
        [
            [np.diag([8.0, 8.0]), -np.diag([32.0, 16.0])],
            [-np.diag([32.0, 16.0]), np.diag([160.0, 64.0])],
        ]
    )
    assert_close(info_b, expected)
    assert_close(np.linalg.det(info_b), 65536.0)
    assert_close(bound_b([0.0], 4, SIGMA, TS).det, 102400.0)
    assert_close(np.linalg.det(info_b) / bound_b([0.0], 4, SIGMA, TS).det, 0.64)


def test_t3_three_ranges_leave_the_y_velocity_unobservable():
    """T3: (10,0),(0,10),(-10,0) give I_A = diag(8, 4) and det I_B = 0 (relative to the
    Hadamard bound prod diag I_B, 1e-9)."""
    p_trk, q_tgt = path([(10, 0), (0, 10), (-10, 0)])
    assert_close(fim_a(NO_PRIOR_A, p_trk, q_tgt, 0.0, SIGMA), np.diag([8.0, 4.0]))
    info_b = fim_b(NO_PRIOR_B, p_trk, q_tgt, 0.0, SIGMA, TS)
    assert abs(np.linalg.det(info_b)) <= 1e-9 * np.prod(np.diag(info_b))


@pytest.mark.parametrize(
    ("radius", "velocity"),
    [(10.0, (0.0, 0.0)), (75.0, (0.3, -0.2)), (3.0, (1.5, 0.4))],
    ids=["r10-still", "r75-moving", "r3-fast"],
)
def test_t4_circling_in_six_steps_attains_the_a_bound(radius, velocity):
    """T4: N = 6, k = 12 at equal depth gives I_A = 24 I, det 576 = bound, for any radius and
    target velocity."""
    p_trk, q_tgt = orbit(6, 12, radius, gamma0=0.4, velocity=velocity)
    info = fim_a(NO_PRIOR_A, p_trk, q_tgt, 0.0, SIGMA)
    assert_close(info, 24.0 * np.eye(2))
    assert_close(np.linalg.det(info), 576.0)
    assert_close(bound_a([0.0], 12, SIGMA).det, 576.0)


@pytest.mark.parametrize(
    ("steps", "k"), [(3, 3), (3, 9), (4, 8), (5, 10), (7, 14), (8, 8)], ids=str
)
def test_t4_circling_ratio_is_one_for_k_a_multiple_of_n(steps, k):
    """T4: det I_A / det I-bar_A = 1 for every N >= 3 and k in N ℕ."""
    p_trk, q_tgt = orbit(steps, k, 20.0, gamma0=1.3, direction=-1, velocity=(0.2, 0.1))
    info = fim_a(NO_PRIOR_A, p_trk, q_tgt, 0.0, SIGMA)
    assert_close(np.linalg.det(info) / bound_a([0.0], k, SIGMA).det, 1.0)


@pytest.mark.parametrize(("steps", "k"), [(4, 2), (6, 3), (6, 9), (8, 4)], ids=str)
def test_t4_even_n_attains_the_a_bound_at_half_turns(steps, k):
    """§4.4 item 1 (review change): for even N, k in (N/2) ℕ already gives ratio 1 (model A)."""
    p_trk, q_tgt = orbit(steps, k, 20.0, gamma0=0.5)
    info = fim_a(NO_PRIOR_A, p_trk, q_tgt, 0.0, SIGMA)
    assert_close(np.linalg.det(info) / bound_a([0.0], k, SIGMA).det, 1.0)


def test_t5_depth_offset_rewards_ranges_at_d_max():
    """T5: dz = 5, d_max = 100: c = 0.0025, rho = 99.8749 (1e-6, as printed); circling at rho
    (N = 6, k = 12) gives I_A = 23.94 I, det 573.1236 = bound; at 50 m s = 0.990099 (1e-6) and
    the determinant is strictly smaller."""
    dz = 5.0
    assert_close(depth_ratio(dz, D_MAX), 0.0025)
    rho = horizontal_radius(dz, D_MAX)
    assert_close(rho, 99.8749, rtol=1e-6)
    p_trk, q_tgt = orbit(6, 12, rho, gamma0=0.2)
    info = fim_a(NO_PRIOR_A, p_trk, q_tgt, dz, SIGMA)
    assert_close(info, 23.94 * np.eye(2))
    assert_close(np.linalg.det(info), 573.1236)
    assert_close(bound_a([depth_ratio(dz, D_MAX)], 12, SIGMA).det, 573.1236)
    near_trk, near_tgt = orbit(6, 12, 50.0, gamma0=0.2)
    a, b = direction_cosines(near_trk, near_tgt, dz)
    assert_close(a**2 + b**2, np.full((1, 12), 0.990099), rtol=1e-6)
    assert np.linalg.det(fim_a(NO_PRIOR_A, near_trk, near_tgt, dz, SIGMA)) < 573.1236


@pytest.mark.parametrize(
    ("bearings", "expected"),
    [((0, 120, 240), 72.0), ((0, 60, 120), 72.0), ((30, 120), 48.0)],
    ids=["p3-uniform", "p3-0-60-120", "p2-orthogonal"],
)
def test_t6_uniform_and_orthogonal_trackers(bearings, expected):
    """T6: k = 12 at equal depth: p = 3 at 120 deg and at 0/60/120 deg give 72 I (det 5184),
    p = 2 orthogonal gives 48 I (det 2304)."""
    p_trk, q_tgt = fixed_bearings(bearings, 12)
    info = fim_a(NO_PRIOR_A, p_trk, q_tgt, 0.0, SIGMA)
    assert_close(info, expected * np.eye(2))
    assert_close(np.linalg.det(info), expected**2)


def test_t6_opposite_static_trackers_carry_no_determinant():
    """T6: p = 2 opposite with the same bearing at every instant gives det I_A = 0 (absolute
    1e-9): each instant adds the same rank-one matrix."""
    p_trk, q_tgt = fixed_bearings((30, 210), 12)
    assert abs(np.linalg.det(fim_a(NO_PRIOR_A, p_trk, q_tgt, 0.0, SIGMA))) <= 1e-9


@pytest.mark.parametrize(
    ("p", "k", "expected"),
    [(1, 12, 753_831_936.0), (2, 10, 2.78784e9), (3, 12, 6.1060386816e10)],
    ids=["p1-k12", "p2-k10", "p3-k12"],
)
def test_t7_values_of_the_b_bound(p, k, expected):
    """T7: det I-bar_B at equal depth: 753 831 936, 2.78784e9 and 6.1060386816e10."""
    bound = bound_b(np.zeros(p), k, SIGMA, TS)
    assert_close(bound.det, expected)
    assert_close(np.linalg.det(bound.matrix), expected)


def test_t7_log_of_the_b_bound():
    """T7: ln 753 831 936 = 20.44068 (1e-6, as printed)."""
    assert_close(bound_b([0.0], 12, SIGMA, TS).log_det, 20.44068, rtol=1e-6)


@pytest.mark.parametrize(
    "bearings", [(30, 120), (0, 120, 240), (10, 100, 190, 280)], ids=["p2", "p3", "p4"]
)
def test_t7_orthogonal_and_uniform_trackers_attain_the_b_bound_for_every_k(bearings):
    """T7: orthogonal (p = 2) and uniform (p >= 3) trackers give I_B = I-bar_B for k = 2..12."""
    for k in range(2, 13):
        p_trk, q_tgt = fixed_bearings(bearings, k)
        info = fim_b(NO_PRIOR_B, p_trk, q_tgt, 0.0, SIGMA, TS)
        bound = bound_b(np.zeros(len(bearings)), k, SIGMA, TS)
        assert_close(info, bound.matrix)
        assert_close(np.linalg.det(info), bound.det)


T8_TABLE = [
    (4, 4, 0.640000),
    (6, 6, 0.771429),
    (3, 6, 0.771429),
    (4, 8, 0.907029),
    (12, 12, 0.818084),
    (6, 12, 0.944056),
    (8, 16, 0.952388),
    (12, 24, 0.957390),
    (6, 30, 0.991101),
    (6, 60, 0.997777),
]


@pytest.mark.parametrize(
    ("steps", "k", "ratio"), T8_TABLE, ids=[f"N{n}-k{k}" for n, k, _ in T8_TABLE]
)
@pytest.mark.parametrize(("gamma0", "direction"), [(0.0, 1), (2.1, -1)], ids=["ccw", "cw"])
def test_t8_circling_ratio_of_model_b(steps, k, ratio, gamma0, direction):
    """T8: p = 1 circling, det I_B / det I-bar_B as tabulated (1e-6), for either start angle
    and direction."""
    p_trk, q_tgt = orbit(steps, k, 30.0, gamma0=gamma0, direction=direction)
    info = fim_b(NO_PRIOR_B, p_trk, q_tgt, 0.0, SIGMA, TS)
    assert_close(np.linalg.det(info) / bound_b([0.0], k, SIGMA, TS).det, ratio, rtol=1e-6)


# --- T9-T12: the bound holds, several targets, priors --------------------------------------------


def test_t9_no_random_geometry_beats_the_bounds():
    """T9: 2000 random geometries (p in {1,2,3}, k in [2,14], depths in [-30,30] m, ranges at
    most d_max) all give det / bound <= 1 (to 1e-9) for both models."""
    rng = np.random.default_rng(5009)
    count = 2000
    ps = rng.integers(1, 4, count)
    ks = rng.integers(2, 15, count)
    worst_a = worst_b = 0.0
    for p in range(1, 4):
        for k in range(2, 15):
            m = int(np.sum((ps == p) & (ks == k)))
            if m == 0:
                continue
            dz = rng.uniform(-30, 30, (m, p))
            q_tgt = np.cumsum(rng.uniform(-4, 4, (m, k, 2)), axis=-2)
            radius = horizontal_radius(dz, D_MAX)[..., None] * np.sqrt(rng.uniform(0, 1, (m, p, k)))
            angle = rng.uniform(0, 2 * np.pi, (m, p, k))
            offsets = radius[..., None] * np.stack([np.cos(angle), np.sin(angle)], axis=-1)
            p_trk = q_tgt[:, None] + offsets
            c = depth_ratio(dz, D_MAX)
            det_a = np.linalg.det(fim_a(NO_PRIOR_A, p_trk, q_tgt, dz, SIGMA))
            det_b = np.linalg.det(fim_b(NO_PRIOR_B, p_trk, q_tgt, dz, SIGMA, TS))
            worst_a = max(worst_a, float(np.max(det_a / bound_a(c, k, SIGMA).det)))
            worst_b = max(worst_b, float(np.max(det_b / bound_b(c, k, SIGMA, TS).det)))
    assert worst_a <= 1.0 + 1e-9
    assert worst_b <= 1.0 + 1e-9


def t10_geometry(k=10):
    """T10: Table 5.1 (trackers at depth 0, targets at 5 m and 8 m, q_0 = (5,-5) and (0,0)),
    two trackers orthogonal to each target at its own radius rho^[alpha], turning 0.3 rad per
    sample. Returns p_trk (2, 2, k, 2), q_tgt (2, k, 2), dz (2, 2)."""
    dz = np.array([[-5.0, -5.0], [-8.0, -8.0]])
    n = np.arange(1, k + 1)
    starts = np.array([[5.0, -5.0], [0.0, 0.0]])
    q_tgt = starts[:, None, :] + np.outer(n * TS, [0.25, 0.3])[None]
    gamma = 0.3 * n + np.array([0.0, np.pi / 2])[:, None]  # (trackers, k)
    unit = np.stack([np.cos(gamma), np.sin(gamma)], axis=-1)
    rho = horizontal_radius(dz, D_MAX)  # (targets, trackers)
    p_trk = q_tgt[:, None] + rho[..., None, None] * unit[None]
    return p_trk, q_tgt, dz


def test_t10_two_targets_at_table_5_1_depths():
    """T10: I-bar^[1]_A = 39.9 I, I-bar^[2]_A = 39.744 I, joint det = product = 2 514 715.97
    (as printed, to 0.005), attained by the orthogonal trackers at rho^[alpha]; the joint
    log-determinant is the sum over the blocks."""
    p_trk, q_tgt, dz = t10_geometry()
    bound = bound_a(depth_ratio(dz, D_MAX), 10, SIGMA)
    assert_close(bound.matrix[0], 39.9 * np.eye(2))
    assert_close(bound.matrix[1], 39.744 * np.eye(2))
    joint = float(np.prod(bound.det))
    assert_close(joint, (39.9 * 39.744) ** 2)
    assert abs(joint - 2_514_715.97) <= 0.005
    blocks = fim_a(NO_PRIOR_A, p_trk, q_tgt, dz, SIGMA)
    assert blocks.shape == (2, 2, 2)
    assert_close(blocks, bound.matrix)
    assert_close(joint_log_det(blocks), math.log(joint))
    assert_close(joint_log_det(blocks), float(np.sum(bound.log_det)))
    blocks_b = fim_b(NO_PRIOR_B, p_trk, q_tgt, dz, SIGMA, TS)
    assert_close(blocks_b, bound_b(depth_ratio(dz, D_MAX), 10, SIGMA, TS).matrix)


def test_joint_log_det_of_a_singular_block_is_minus_infinity():
    """ln det of a block-diagonal FIM with a singular block is -inf."""
    assert joint_log_det(np.stack([np.eye(2), np.diag([1.0, 0.0])])) == -np.inf


def test_t11_prior_step_of_model_a():
    """T11: P_0 = diag(200, 200) and one range from (30, 40) give I_1 = [[1.445, 1.92],
    [1.92, 2.565]], det 0.020025 = det I_0 (1 + 4 200)."""
    info0 = np.diag([1 / 200, 1 / 200])
    p_trk, q_tgt = path([(30.0, 40.0)])
    info = fim_a(info0, p_trk, q_tgt, 0.0, SIGMA)
    assert_close(info, [[1.445, 1.92], [1.92, 2.565]])
    assert_close(np.linalg.det(info), 0.020025)
    assert_close(np.linalg.det(info), np.linalg.det(info0) * (1 + 4 * 200))


def test_t12_prior_step_of_model_b():
    """T12: P_0 = diag(200, 200, 0.5, 0.5) gives A_B^-T P_0^-1 A_B^-1 = [[0.005 I, -0.01 I],
    [-0.01 I, 2.02 I]]; a range from (30, 40) adds Diag(Omega, 0)."""
    info0 = np.diag([1 / 200, 1 / 200, 2.0, 2.0])
    expected = np.kron([[0.005, -0.01], [-0.01, 2.02]], np.eye(2))
    assert_close(fim_step_linear(info0, A_B, NO_PRIOR_B), expected)
    p_trk, q_tgt = path([(30.0, 40.0)])
    expected[:2, :2] += [[1.44, 1.92], [1.92, 2.56]]
    assert_close(fim_b(info0, p_trk, q_tgt, 0.0, SIGMA, TS), expected)


# --- T14: geometry predicates --------------------------------------------------------------------


def circling_pair(separation_deg, steps=6, k=12, radius=40.0):
    """Two trackers circling a target at rest, their bearings `separation_deg` apart at every
    instant. Returns p_trk (2, k, 2) and q_tgt (k, 2)."""
    first, q_tgt = orbit(steps, k, radius)
    second, _ = orbit(steps, k, radius, gamma0=np.radians(separation_deg))
    return np.concatenate([first, second]), q_tgt


T14_CASES = {
    # name: (p_trk, q_tgt, dz, attains A, attains B)
    "T4-circling-N6-k12": (*orbit(6, 12, 40.0, gamma0=0.7), 0.0, True, False),
    "T6-p3-uniform": (*fixed_bearings((0, 120, 240), 12), 0.0, True, True),
    "T6-p3-0-60-120": (*fixed_bearings((0, 60, 120), 12), 0.0, True, True),
    "T6-p2-orthogonal": (*fixed_bearings((30, 120), 12), 0.0, True, True),
    "p2-at-60deg": (*fixed_bearings((30, 90), 12), 0.0, False, False),
    "p2-opposite": (*fixed_bearings((30, 210), 12), 0.0, False, False),
    # 60 deg apart at every instant but turning 60 deg per sample: the window sum (E2-A) vanishes
    "p2-at-60deg-circling": (*circling_pair(60.0), 0.0, True, False),
    "T5-circling-inside-rho": (*orbit(6, 12, 50.0), 5.0, False, False),
}


@pytest.mark.parametrize("name", list(T14_CASES))
def test_t14_geometry_predicates(name):
    """T14: the predicates (E1 with E2-A, or E1 with E2-B for m = 0,1,2; rtol 1e-6) say True
    for T4 (model A only), T6 bar the opposite case; False for p = 2 at 60 deg (static) and
    opposite, and for circling inside rho (E1). A pair 60 deg apart that circles in N = 6 steps
    attains the A bound (the criterion is the window sum). Each answer agrees with
    det I / det I-bar = 1 to 1e-6."""
    p_trk, q_tgt, dz, expect_a, expect_b = T14_CASES[name]
    assert bool(attains_bound_a(p_trk, q_tgt, dz, D_MAX)) is expect_a
    assert bool(attains_bound_b(p_trk, q_tgt, dz, D_MAX)) is expect_b
    c = np.broadcast_to(depth_ratio(dz, D_MAX), p_trk.shape[:1])
    ratio_a = np.linalg.det(fim_a(NO_PRIOR_A, p_trk, q_tgt, dz, SIGMA)) / bound_a(c, 12, SIGMA).det
    ratio_b = (
        np.linalg.det(fim_b(NO_PRIOR_B, p_trk, q_tgt, dz, SIGMA, TS))
        / bound_b(c, 12, SIGMA, TS).det
    )
    assert bool(abs(ratio_a - 1.0) <= GEOMETRY_RTOL) is expect_a
    assert bool(abs(ratio_b - 1.0) <= GEOMETRY_RTOL) is expect_b


def test_t14_predicates_are_per_target_for_t10():
    """T14: the T10 geometry attains both bounds for each target (one answer per target)."""
    p_trk, q_tgt, dz = t10_geometry()
    assert attains_bound_a(p_trk, q_tgt, dz, D_MAX).tolist() == [True, True]
    assert attains_bound_b(p_trk, q_tgt, dz, D_MAX).tolist() == [True, True]


def test_t14_residuals_of_the_circling_tracker():
    """§4.4 item 1: circling with N = 6, k = 12 has E1 = E2-A = 0 but E2-B(m = 1) != 0, since
    sum_n n exp(j 2 n w) != 0; the residuals have one (A) and three (B) entries."""
    p_trk, q_tgt = orbit(6, 12, 40.0)
    res_a = geometry_residual_a(p_trk, q_tgt, 0.0, D_MAX)
    res_b = geometry_residual_b(p_trk, q_tgt, 0.0, D_MAX)
    assert res_a.e2.shape == (1,) and res_b.e2.shape == (3,)
    assert res_a.worst <= 1e-12 and res_b.e1 <= 1e-12 and res_b.e2[0] <= 1e-12
    assert res_b.e2[1] > 0.01


# --- bad input ------------------------------------------------------------------------------------


def test_bad_input_names_the_quantity():
    """Non-positive sigma, zero range, mismatched instants and a bad c are ValueErrors."""
    p_trk, q_tgt = path([(10.0, 0.0)])
    with pytest.raises(ValueError, match=r"`sigma` must be > 0, found 0"):
        fim_a(NO_PRIOR_A, p_trk, q_tgt, 0.0, 0.0)
    with pytest.raises(ValueError, match="zero range"):
        omega([1.0, 2.0], [1.0, 2.0], 0.0, SIGMA)
    with pytest.raises(ValueError, match="zero range"):
        fim_b(NO_PRIOR_B, *path([(0.0, 0.0)]), 0.0, SIGMA, TS)
    with pytest.raises(ValueError, match="2 instants and `q_tgt` 1"):
        fim_a(NO_PRIOR_A, np.zeros((1, 2, 2)) + 5.0, np.zeros((1, 2)), 0.0, SIGMA)
    with pytest.raises(ValueError, match=r"`info0` must have shape \(\.\.\., 4, 4\)"):
        fim_b(NO_PRIOR_A, p_trk, q_tgt, 0.0, SIGMA, TS)
    with pytest.raises(ValueError, match=r"depth ratios `c` must lie in \[0, 1\]"):
        bound_a([1.5], 4, SIGMA)
    with pytest.raises(ValueError, match=r"`k` must be an integer >= 1, found 0"):
        bound_b([0.0], 0, SIGMA, TS)
