"""Ctrl-C stops every run with exit status 130 and one line, IPOPT solves included."""

import os
import signal
import subprocess
import sys
import threading
import time

import casadi as ca
import numpy as np
import pytest

from etcsim import cli
from etcsim.cpf.mpc import PathFollowerMpc
from etcsim.interrupts import call_interruptibly
from etcsim.threads import THREAD_VARIABLES
from tests.conftest import SCENARIOS


def _sigint_self():
    os.kill(os.getpid(), signal.SIGINT)
    time.sleep(0.01)  # the handler runs before the call returns


def test_an_interrupt_during_the_call_is_raised_after_it():
    """The call completes undisturbed; KeyboardInterrupt follows."""
    done = []
    with pytest.raises(KeyboardInterrupt):
        call_interruptibly(lambda: (_sigint_self(), done.append(1)))
    assert done == [1]
    assert call_interruptibly(lambda x: 2 * x, 21) == 42
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_an_ignored_interrupt_stays_ignored():
    """A sweep worker ignores SIGINT (its parent decides): the call returns its value."""
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        assert call_interruptibly(lambda: (_sigint_self(), 7)[1]) == 7
    finally:
        signal.signal(signal.SIGINT, previous)


def test_a_sigint_during_ipopt_solves_is_never_swallowed():
    """IPOPT turns a SIGINT into a failed solve (NonIpopt_Exception_Thrown) and drops the
    KeyboardInterrupt; through `call_interruptibly` every SIGINT ends the loop."""
    x = ca.SX.sym("x", 2000)
    objective = ca.sum1(ca.exp(x) * ca.sin(x) ** 2) + ca.sumsqr(x[1:] - x[:-1] ** 3)
    options = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes"}
    options |= {"ipopt.max_iter": 300, "ipopt.tol": 1e-30, "ipopt.acceptable_iter": 0}
    solver = ca.nlpsol("s", "ipopt", {"x": x, "f": objective, "g": ca.sum1(x**2)}, options)
    for delay in (0.05, 0.13, 0.31):
        timer = threading.Timer(delay, os.kill, (os.getpid(), signal.SIGINT))
        timer.start()
        with pytest.raises(KeyboardInterrupt):
            for _ in range(200):
                call_interruptibly(solver, x0=1, lbg=1, ubg=2)
        timer.join()


class _Interrupting:
    """An IPOPT solver that receives SIGINT during its `at`-th solve."""

    def __init__(self, solver, at):
        self.solver, self.at, self.calls = solver, at, 0

    def __call__(self, **kwargs):
        self.calls += 1
        if self.calls == self.at:
            _sigint_self()
        return self.solver(**kwargs)

    def stats(self):
        return self.solver.stats()


def test_ctrl_c_in_an_mpc_solve_stops_the_cpf_run(monkeypatch, tmp_path, capsys):
    """Exit 130, one line, no run folder: not a failed solve and a fallback law."""
    build = PathFollowerMpc.build

    def interrupting_build(self):
        built = build(self)
        built._solver = _Interrupting(built._solver, at=3)
        return built

    monkeypatch.setattr(PathFollowerMpc, "build", interrupting_build)
    out = tmp_path / "run"
    args = ["run", str(SCENARIOS / "cpf_delay.yaml"), "--out", str(out), "--set", "horizon=2"]
    assert cli.main(args) == 130
    assert capsys.readouterr().err.splitlines() == ["error: interrupted; no run folder written"]
    assert not out.exists()


@pytest.mark.timeout(300)  # a process that ignores SIGINT times the test out
def test_ctrl_c_on_a_long_consensus_run_is_one_line(tmp_path):
    """SIGINT to a running process, at ten instants through its first compiled segments
    (numba's dispatch turned one that landed there into a SystemError, exit 1): exit 130, one
    line on stderr, no traceback."""
    out = tmp_path / "run"
    args = ["run", str(SCENARIOS / "consensus_six_agents.yaml"), "--out", str(out)]
    # The child runs in a user's default environment: without the thread variables the test
    # processes set for themselves (tests/conftest.py).
    env = {k: v for k, v in os.environ.items() if k not in THREAD_VARIABLES}
    for delay in np.linspace(1.0, 2.8, 10):
        proc = subprocess.Popen(
            [sys.executable, "-m", "etcsim", *args, "--set", "horizon=10000"],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env=env,
        )
        time.sleep(delay)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate()
        assert proc.returncode == 130, f"SIGINT after {delay:.1f} s: {err}"
        assert err.splitlines() == ["error: interrupted; no run folder written"]
        assert not out.exists()
