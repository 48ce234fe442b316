"""Spec 03 unit claims: geometry, error dynamics, the Lyapunov law (C11), Lemmas 3.4-3.5 (C13),
the condition checker (§8.1 item 1) and the quiescent-spread constant (C9)."""

import math

import numpy as np
import pytest

from etcsim.cpf.coordination import DesiredSpeed, condition_margins, quiescent_spread_factor
from etcsim.cpf.model import (
    error_dynamics,
    lyapunov,
    lyapunov_law,
    lyapunov_rate,
    lyapunov_rate_under_law,
    path_error,
    unicycle_step,
    wrap_angle,
)
from etcsim.cpf.paths import CirclePaths, LinePaths, ParametricPaths, build_paths
from etcsim.engine.topology import Topology

LINES = LinePaths(a=50.0, c=(0, 0.1, 0.2, 0.1, 0), d=(-10, -5, 0, 5, 10))
CIRCLES = CirclePaths(a=(30.0, 33.0, 36.0, 39.0, 42.0))
K1 = (0.30, 0.33, 0.36, 0.39, 0.42)


def test_path_geometry():
    line = build_paths(LINES)[2]
    assert line.at(0.3) == pytest.approx((50 * (0.3 - 0.2), 0.0, 50.0, 0.0, 0.0))
    circle = build_paths(CIRCLES)[1]
    xd, yd, g, kappa, psi = circle.at(1.0)
    assert (xd, yd) == pytest.approx((33 * math.cos(1.0), 33 * math.sin(1.0)))
    assert g == pytest.approx(33.0) and kappa == pytest.approx(1 / 33)
    assert psi == pytest.approx(1.0 + math.pi / 2)
    parametric = build_paths(ParametricPaths(x=("33*cos(gamma)",), y=("33*sin(gamma)",)))[0]
    np.testing.assert_allclose(parametric.at(1.0), circle.at(1.0), rtol=1e-14)


@pytest.mark.parametrize("family", [LINES, CIRCLES], ids=["line", "circle"])
def test_error_dynamics_match_finite_difference(family, rng):
    """(3.14) against a central difference of the geometric definition (3.4)."""
    path = build_paths(family)[0]
    for _ in range(20):
        x, y, psi, gamma = rng.normal(0, 5), rng.normal(0, 5), rng.uniform(-3, 3), rng.uniform(0, 1)
        u, v_gamma, r = rng.uniform(0.2, 2), rng.uniform(-0.05, 0.05), rng.uniform(-0.2, 0.2)

        def err(h, x=x, y=y, psi=psi, u=u, r=r, gamma=gamma, v_gamma=v_gamma):
            xs, ys, ps = unicycle_step(x, y, psi, u, r, h)
            xd, yd, _, _, psi_p = path.at(gamma + v_gamma * h)
            ex, ey, _ = path_error(xs, ys, ps, xd, yd, psi_p)
            return np.array([ex, ey, ps - psi_p])

        h = 1e-6
        fd = (err(h) - err(-h)) / (2 * h)
        xd, yd, g, kappa, psi_p = path.at(gamma)
        ex, ey, epsi = path_error(x, y, psi, xd, yd, psi_p)
        np.testing.assert_allclose(
            error_dynamics(ex, ey, epsi, v_gamma, r, g, kappa, u), fd, atol=1e-6
        )


def test_lyapunov_law_is_feasible_and_decreasing(rng):
    """C11: u_n in U_pf for every x when (3.44), (3.46) hold; dV/dx f(x, u_n) equals (3.68)."""
    k2, k3, v_max, r_max = 0.06, 0.09, 0.05, 0.2
    for family in (LINES, CIRCLES):
        for i, path in enumerate(build_paths(family)):
            _, _, g, kappa, _ = path.at(0.0)
            for _ in range(200):
                ex, ey = rng.normal(0, 20, size=2)
                epsi = rng.uniform(-math.pi, math.pi)
                u = g * (0.02 + rng.uniform(-0.008, 0.008))
                v_gamma, r = lyapunov_law(ex, ey, epsi, g, kappa, u, K1[i], k2, k3)
                assert abs(v_gamma) <= v_max + 1e-12 and abs(r) <= r_max + 1e-12
                rate = lyapunov_rate(ex, ey, epsi, v_gamma, r, g, kappa, u, k3)
                assert rate == pytest.approx(
                    lyapunov_rate_under_law(ex, ey, epsi, K1[i], k2, k3), abs=1e-12
                )
                assert rate <= 1e-15


def test_lyapunov_function():
    assert lyapunov(0.0, 0.0, 0.0, 0.09) == 0.0
    assert lyapunov(1.0, 0.0, 0.5, 0.09) == pytest.approx(0.045 * math.log(2) + 0.125)


def test_wrap_angle_range():
    for a in np.linspace(-20, 20, 401):
        w = wrap_angle(a)
        assert -math.pi < w <= math.pi
        assert math.isclose(math.cos(w), math.cos(a), abs_tol=1e-12)


def test_lemma_3_4_and_3_5(rng):
    """C13 on random inputs: Laplacian bounds and the tanh inequality."""
    path5 = Topology.from_edges([[1, 2], [2, 3], [3, 4], [4, 5]], directed=False)
    lap = path5.laplacian()
    lam = np.sort(np.linalg.eigvalsh(lap))
    for _ in range(200):
        x = rng.normal(size=5)
        x -= x.mean()
        q = x @ lap @ x
        assert lam[1] * x @ x - 1e-12 <= q <= lam[-1] * x @ x + 1e-12
        lx = np.linalg.norm(lap @ x)
        assert lam[1] * np.linalg.norm(x) - 1e-12 <= lx <= lam[-1] * np.linalg.norm(x) + 1e-12
    n, theta = 4, 0.5
    for _ in range(500):
        y = rng.normal(size=n)
        x = rng.normal(size=n)
        scale = (2 * n - 1) * np.abs(y).max() / theta
        x *= scale / np.abs(x).max() * rng.uniform(1, 3)
        m = np.abs(x).max()
        assert -x @ np.tanh(x + y) <= -0.5 * m * np.tanh((1 - theta) * m) + 1e-12


def test_condition_margins_of_the_missions():
    """§8.1 item 1 with the §7.1 table: all hold, (3.46b) with equality on the circles."""
    common = dict(
        speed=DesiredSpeed(0.02, None, 0.0, (0.0, 1.0)),
        k_c=0.008,
        u_min=0.2,
        u_max=2.0,
        r_max=0.2,
        v_max=0.05,
        k1=K1,
        k2=0.06,
        k3=0.09,
    )
    lines = condition_margins(build_paths(LINES), np.linspace(-1, 3, 101), **common)
    assert lines["C1.2 c_u > 0 (vehicle 1)"] == pytest.approx(0.8)
    assert lines["(3.24) k_c <= c_u / g_max (vehicle 1)"] == pytest.approx(0.016 - 0.008)
    assert lines["(3.46a) k1 <= v_max g_min - (v_d + k_c) g_max (vehicle 1)"] == pytest.approx(
        1.1 - 0.30
    )
    assert min(lines.values()) > 0
    circles = condition_margins(build_paths(CIRCLES), np.linspace(-1, 3, 101), **common)
    assert circles["C1.2 c_u > 0 (vehicle 1)"] == pytest.approx(0.4)
    assert circles["(3.24) k_c <= c_u / g_max (vehicle 5)"] == pytest.approx(
        min(0.84 - 0.2, 2 - 0.84) / 42 - 0.008
    )
    b = [v for k, v in circles.items() if k.startswith("(3.46b)")]
    assert max(abs(v) for v in b) < 1e-12, "(3.46b) holds with equality"
    assert min(circles.values()) > -1e-12


def test_quiescent_spread_constant_of_the_path_graph():
    """C9: c_G = 6 for the path P5."""
    path5 = Topology.from_edges([[1, 2], [2, 3], [3, 4], [4, 5]], directed=False)
    assert quiescent_spread_factor(path5.adjacency) == pytest.approx(6.0)


def test_unicycle_step_matches_integration():
    from scipy.integrate import solve_ivp

    u, r = 1.3, 0.17
    sol = solve_ivp(
        lambda t, s: [u * math.cos(s[2]), u * math.sin(s[2]), r],
        (0, 2.0),
        [1.0, -2.0, 0.4],
        rtol=1e-12,
        atol=1e-12,
    )
    np.testing.assert_allclose(unicycle_step(1.0, -2.0, 0.4, u, r, 2.0), sol.y[:, -1], atol=1e-9)
