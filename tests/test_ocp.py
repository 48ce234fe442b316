"""`etcsim.ocp`: the RK4 and the IPOPT verdict that the CPF and SLAP MPCs share."""

import math

import casadi as ca
import numpy as np
import pytest

from etcsim.ocp import IPOPT_ACCEPTED, ipopt_succeeded, rk4


def cubic(t, y):
    """y' = 1 - 2 t + 3 t^2 - t^3 / 2, whose solution is `cubic_solution`."""
    return 1.0 - 2.0 * t + 3.0 * t**2 - 0.5 * t**3


def cubic_solution(t):
    return t - t**2 + t**3 - t**4 / 8


@pytest.mark.parametrize("substeps", [1, 3])
def test_rk4_integrates_a_cubic_in_time_exactly(substeps):
    """RK4 is Simpson's rule on y' = p(t), exact for deg p <= 3: the step times t + s h and
    t + s h + h/2 are where they belong, to 1e-14 relative."""
    y = rk4(cubic, 0.5, cubic_solution(0.5), 1.7, substeps)
    assert y == pytest.approx(cubic_solution(2.2), rel=1e-14)


def test_one_step_on_a_linear_system_is_the_fourth_order_taylor_polynomial():
    """y' = A y: one step is (I + Z + Z^2/2 + Z^3/6 + Z^4/24) y with Z = A h, to 1e-15."""
    a = np.array([[0.0, 1.0], [-4.0, -0.3]])
    y0 = np.array([1.0, -0.5])
    z = a * 0.1
    taylor = sum(np.linalg.matrix_power(z, j) / math.factorial(j) for j in range(5))
    np.testing.assert_allclose(rk4(lambda t, y: a @ y, 0.0, y0, 0.1), taylor @ y0, atol=1e-15)


def test_numpy_and_casadi_steps_agree():
    """The same rate on floats and on SX symbols (style C7): one expression, the same numbers."""

    def rate(t, y):
        cos = ca.cos if isinstance(y, ca.SX) else np.cos
        return y * cos(t) + t

    y = ca.SX.sym("y")
    f = ca.Function("step", [y], [rk4(rate, 0.3, y, 0.8, 4)])
    for y0 in (-1.0, 0.0, 2.5):
        assert float(f(y0)) == pytest.approx(rk4(rate, 0.3, y0, 0.8, 4), rel=1e-15, abs=1e-15)


def test_fewer_than_one_substep_is_refused():
    with pytest.raises(ValueError, match="`substeps` must be at least 1, found 0"):
        rk4(cubic, 0.0, 0.0, 1.0, 0)


@pytest.mark.parametrize(
    ("status", "accepted"),
    [
        ("Solve_Succeeded", True),
        ("Solved_To_Acceptable_Level", True),
        ("Maximum_Iterations_Exceeded", False),
        ("Infeasible_Problem_Detected", False),
        ("Restoration_Failed", False),
    ],
)
def test_only_the_two_converged_statuses_are_accepted(status, accepted):
    assert ipopt_succeeded({"return_status": status, "success": True}) is accepted
    assert (status in IPOPT_ACCEPTED) is accepted


def test_the_verdict_agrees_with_casadis_success_flag_on_real_solves():
    """A converging and an iteration-limited IPOPT solve: the same verdict as CasADi's."""
    x = ca.SX.sym("x", 2)
    nlp = {"x": x, "f": (x[0] - 1) ** 2 + 10 * (x[1] - x[0] ** 2) ** 2, "g": x[0] + x[1]}
    verdicts = []
    for max_iter in (200, 1):
        opts = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes"}
        solver = ca.nlpsol("s", "ipopt", nlp, opts | {"ipopt.max_iter": max_iter})
        solver(x0=[-1.0, 2.0], lbg=-1.0, ubg=3.0)
        stats = solver.stats()
        assert ipopt_succeeded(stats) is bool(stats["success"])
        verdicts.append(ipopt_succeeded(stats))
    assert verdicts == [True, False]
