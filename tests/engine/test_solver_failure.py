"""A solver that fails on a non-finite right-hand side stops the run with one line, exit 1."""

import math
import re

import numpy as np
import pytest

from etcsim.cli import main
from etcsim.engine.integrate import propagate_ode
from etcsim.errors import EtcsimError, ScenarioError, SolverError
from tests.conftest import SCENARIOS


def fun_blowup(t, z):
    """z' = z^2 from z(0) = 1: z = 1 / (1 - t), which escapes to infinity at t = 1."""
    return z**2


@pytest.mark.parametrize("method", ["RK45", "DOP853", "Radau", "LSODA"])
def test_finite_time_blowup_names_method_and_instant(method):
    """Every method stops near the escape time t = 1 with a `SolverError` carrying it."""
    with pytest.raises(SolverError) as info:
        propagate_ode(fun_blowup, 0.0, np.ones(1), 2.0, (), rtol=1e-9, atol=1e-11, method=method)
    exc = info.value
    assert exc.method == method
    assert 0.9 < exc.t <= 1.0 + 1e-6
    assert not isinstance(exc, ScenarioError)
    text = str(exc)
    assert text.startswith(f"error: solver {method} failed at t=")
    assert "\n" not in text


def test_non_finite_rhs_at_the_start_is_named():
    """A right-hand side that is NaN where the segment starts fails at once, saying so."""
    with pytest.raises(SolverError, match=r"non-finite right-hand side") as info:
        propagate_ode(lambda t, z: z * math.nan, 0.5, np.ones(2), 1.0, (), rtol=1e-9, atol=1e-11)
    assert info.value.t == 0.5


def test_error_survives_simpy_re_raise():
    """simpy re-raises a process's exception as ``type(exc)(*exc.args)``: nothing is lost."""
    exc = SolverError(0.25, "RK45", "non-finite right-hand side", agent=3)
    again = type(exc)(*exc.args)
    assert str(again) == str(exc)
    assert "agent 3" in str(again)
    assert (again.t, again.method, again.agent) == (0.25, "RK45", 3)
    assert str(exc.for_agent(4)).count("agent 4") == 1


def test_run_that_blows_up_is_one_line_exit_1(capsys, tmp_path):
    """A state that escapes to infinity mid-run (finite on the validation probe): exit 1."""
    f = "consensus.f={kind: expression, components: ['0', '0', '0', 'x4*x4']}"
    argv = ["run", str(SCENARIOS / "consensus_six_agents.yaml"), "--set", f]
    # Periodic broadcasts: no exact trigger, which would stop the run as Zeno first.
    argv += ["--set", "consensus.law=periodic", "--set", "horizon=2"]
    argv += ["--out", str(tmp_path / "run")]
    status = main(argv)
    err = capsys.readouterr().err
    assert status == 1, err
    assert len(err.splitlines()) == 1, err
    assert err.startswith("error: solver RK45 failed at t="), err
    assert re.search(r" s \(agent \d\): ", err), err
    assert not (tmp_path / "run").exists()
    assert issubclass(SolverError, EtcsimError)


def test_a_diverging_linear_run_is_one_line_exit_1(capsys, tmp_path):
    """Periodic DEC coordination with k_c T_c = 100 diverges; the exact LTI path meets the
    non-finite state in one line (numpy's eigen-decomposition error before)."""
    argv = ["run", str(SCENARIOS / "dec_coordination_2d.yaml"), "--out", str(tmp_path / "run")]
    argv += ["--set", "dec.coordination.mode=periodic", "--set", "dec.coordination.k_c=1000"]
    status = main(argv)
    err = capsys.readouterr().err
    assert status == 1, err
    assert len(err.splitlines()) == 1, err
    assert re.match(r"error: solver exact LTI failed at t=[\d.]+ s \(agent \d\): non-finite", err)
    assert not (tmp_path / "run").exists()
