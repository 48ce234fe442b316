"""Spec 06 §4: the consensus law on the directed 3-cycle drives the path parameters together."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from etcsim.engine.topology import Topology
from tests.dec.reference import (
    correction_rate,
    correction_speed,
    disagreement,
    extrapolate,
)

# The directed 3-cycle 1 -> 2 -> 3 -> 1 (spec 06 §1.4): N_in(1) = {3}, N_in(2) = {1}, N_in(3) = {2}.
IN = {0: [2], 1: [0], 2: [1]}
K_C, OMEGA = 0.05, 0.02


def _network(t, gamma):
    return [OMEGA + correction_speed(gamma[i], gamma[IN[i]], K_C) for i in range(3)]


def test_continuous_coordination_agrees_at_the_laplacian_rate():
    """xi' = -k_c L xi (6.56): ||xi|| decays as exp(-1.5 k_c t) (Re of L's nonzero eigenvalues),
    and r^T gamma grows at bar-omega exactly (r^T L = 0, r = 1/3)."""
    adjacency = np.zeros((3, 3))
    for i, js in IN.items():
        adjacency[i, js] = 1.0
    r = Topology(adjacency).left_eigenvector()
    assert np.allclose(r, 1 / 3)
    gamma0 = np.array([0.0, 2 * np.pi / 3, 4 * np.pi / 3])
    t = np.linspace(0.0, 200.0, 401)
    sol = solve_ivp(_network, (0.0, 200.0), gamma0, t_eval=t, rtol=1e-10, atol=1e-12)
    xi = np.linalg.norm(disagreement(sol.y.T, r), axis=1)
    rate = -np.polyfit(t[100:], np.log(xi[100:]), 1)[0]
    assert rate == pytest.approx(1.5 * K_C, rel=1e-3)
    assert np.allclose(sol.y.T @ r, gamma0.mean() + OMEGA * t, rtol=1e-9)


def test_copies_and_the_rate_of_the_law():
    """(6.51) is the derivative of (6.44); (6.79) uses bar-omega for every neighbour."""
    gamma, gamma_dot = np.array([0.3, 0.1, 0.7]), np.array([0.02, 0.05, 0.01])
    h = 1e-6
    ahead = correction_speed(gamma[0] + h * gamma_dot[0], gamma[[2]] + h * gamma_dot[[2]], K_C)
    rate = (ahead - correction_speed(gamma[0], gamma[[2]], K_C)) / h
    assert correction_rate(gamma_dot[0], gamma_dot[[2]], K_C) == pytest.approx(rate, rel=1e-6)
    assert correction_rate(0.03, [OMEGA], K_C) == pytest.approx(-K_C * (0.03 - OMEGA))
    assert extrapolate(1.0, OMEGA, 10.0, 12.5) == pytest.approx(1.0 + 2.5 * OMEGA)
