"""A desired speed v_d(gamma) given as an expression (spec 03 §3.1, §3.4, §3.6)."""

import math
import re

import numpy as np
import pytest

from etcsim.analysis.metrics import broadcast_times
from etcsim.cpf.coordination import DesiredSpeed
from etcsim.errors import ScenarioError
from etcsim.runner import simulate
from tests.conftest import scenario

VARYING = ("cpf.v_d_expression=0.02 + 0.004*sin(gamma)", "cpf.v_d_lipschitz=0.004")


def test_time_like_variable_and_flow_match_closed_forms():
    """v_d = a (1 + b gamma): z = ln(1 + b gamma) / (a b), Phi = ((1 + b g0) e^(abt) - 1) / b."""
    a, b = 0.02, 0.5
    speed = DesiredSpeed(0.0, f"{a}*(1 + {b}*gamma)", a * b, (-0.5, 3.0))
    for g in (-0.4, 0.0, 1.5, 2.9):
        assert speed.z(g) == pytest.approx(math.log1p(b * g) / (a * b), rel=1e-6, abs=1e-9)
    g0, t = 0.3, 40.0
    assert speed.flow(g0, t) == pytest.approx(
        ((1 + b * g0) * math.exp(a * b * t) - 1) / b, rel=1e-9
    )
    assert (speed.v_min, speed.v_max) == pytest.approx((a * 0.75, a * 2.5))


def test_constant_written_as_an_expression_gives_the_same_events():
    const = simulate(scenario("cpf_delay_coordination", "horizon=150"))
    expr = simulate(scenario("cpf_delay_coordination", "horizon=150", "cpf.v_d_expression='0.02'"))
    for a, b in zip(broadcast_times(const.events, 5), broadcast_times(expr.events, 5), strict=True):
        assert a.size == b.size
        np.testing.assert_allclose(a, b, atol=1e-6)


def test_varying_speed_coordination_bounds():
    """C4, the Gronwall bound of §3.6 on every interval, and (3.37) with v_d,max - v_d,min."""
    run = simulate(scenario("cpf_delay_coordination", *VARYING))
    m = run.summary["metrics"]
    assert m["gamma_error_excess_max"] <= 1e-9
    assert m["iet_bound_ratio_min"] >= 1 - 1e-9
    assert m["max_receiver_error"] <= 0.105 + (0.008 + 0.008) * 2.0
    assert m["final_gamma_spread"] < 0.05
    assert run.summary["totals"]["broadcasts"] > 0


def test_varying_speed_full_loop():
    """The MPC with v_d(gamma) in its model: inputs feasible, no failure, bounds held."""
    run = simulate(scenario("cpf_delay", "horizon=20.0", *VARYING))
    m = run.summary["metrics"]
    assert m["mpc_failures"] == 0
    assert m["r_abs_max"] <= 0.2 + 1e-12 and m["v_gamma_abs_max"] <= 0.05 + 1e-12
    assert 50 * (0.016 - 0.008) - 1e-9 <= m["u_min_seen"] <= m["u_max_seen"] <= 50 * (0.024 + 0.008)
    assert m["iet_bound_ratio_min"] >= 1 - 1e-9
    assert m["gamma_error_excess_max"] <= 1e-9


@pytest.mark.parametrize(
    ("expression", "message"),
    [
        ("0.02 - gamma", "expected v_d(gamma) > 0 over the mission range"),
        ("0.02 + x", "unknown name 'x'"),
    ],
)
def test_bad_desired_speed_is_refused(expression, message):
    with pytest.raises(ScenarioError, match=re.escape(message)):
        scenario("cpf_delay", f"cpf.v_d_expression={expression}")
