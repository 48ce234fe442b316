"""The thread policy of `etcsim.threads`: one BLAS thread unless the user chose otherwise."""

import os

import numpy as np
import pytest
from threadpoolctl import threadpool_info

from etcsim.threads import THREAD_VARIABLES, limit_threads, one_thread_environment


@pytest.fixture
def no_user_choice(monkeypatch):
    for name in THREAD_VARIABLES:
        monkeypatch.delenv(name, raising=False)


def test_one_thread_environment_sets_and_restores(no_user_choice):
    """Inside the block every variable is 1; afterwards none is set."""
    with one_thread_environment():
        assert all(os.environ[name] == "1" for name in THREAD_VARIABLES)
    assert not any(name in os.environ for name in THREAD_VARIABLES)


def test_user_variables_win(no_user_choice, monkeypatch):
    """A variable the user set keeps its value, inside and after the block."""
    monkeypatch.setenv("OPENBLAS_NUM_THREADS", "3")
    with limit_threads():
        assert os.environ["OPENBLAS_NUM_THREADS"] == "3"
        assert os.environ["OMP_NUM_THREADS"] == "1"
    assert os.environ["OPENBLAS_NUM_THREADS"] == "3"


def test_loaded_pools_limited_at_run_time(no_user_choice):
    """numpy's BLAS, loaded before the block, runs one thread inside it."""
    np.ones(2) @ np.ones(2)
    with limit_threads():
        blas = [p for p in threadpool_info() if p["user_api"] == "blas"]
        assert blas and all(p["num_threads"] == 1 for p in blas)


def test_casadi_openblas_seen_and_limited(no_user_choice):
    """CasADi's own OpenBLAS copy, loaded by IPOPT, is limited too."""
    ca = pytest.importorskip("casadi")
    x = ca.MX.sym("x", 2)
    options = {"print_time": 0, "ipopt.print_level": 0, "ipopt.sb": "yes"}
    ca.nlpsol("s", "ipopt", {"x": x, "f": ca.sumsqr(x - 1)}, options)(x0=[0, 0])
    with limit_threads():
        pools = [p for p in threadpool_info() if "casadi" in p["filepath"]]
        assert pools and all(p["num_threads"] == 1 for p in pools)
