"""Compiled RK45 segments (`etcsim.engine.compiled`) against scipy's RK45 and the scipy path.

The compiled stepper takes scipy's steps (same initial step and step control) with its own
rounding, so step boundaries, interpolants and event times agree with scipy's to far below
``rtol``, not to the bit: the step size follows the error estimate, a sum with cancellation whose
rounding moves it by about 1e-7 of its value, so step boundaries agree to about 1e-7 of a step.
"""

import math

import numpy as np
import pytest
from numba import njit
from scipy.integrate import RK45

from etcsim.engine import compiled as engine_compiled
from etcsim.engine.behaviour import CompiledDerivative, Trigger
from etcsim.engine.compiled import RHS_SIGNATURE, CompiledPropagator, dormand_prince
from etcsim.engine.integrate import propagate_ode
from etcsim.errors import SolverError
from etcsim.runner import simulate
from tests.conftest import broadcasts, scenario

RTOL, ATOL = 1e-9, 1e-11


@njit(RHS_SIGNATURE)
def _forced_decay(t, z, p, dz):
    """z_i' = -p_i z_i + sin(t) + 0.3 z_0 z_1."""
    for i in range(z.size):
        dz[i] = -p[i] * z[i] + math.sin(t) + 0.3 * z[0] * z[1]


@njit(RHS_SIGNATURE)
def _blows_up_after_half(t, z, p, dz):
    """Finite until t = 0.5, then NaN."""
    for i in range(z.size):
        dz[i] = -z[i] if t < 0.5 else math.nan


P = np.array([0.5, 1.5, 3.0])
Z0 = np.array([1.0, -0.5, 2.0])


def _scipy_fun(t, z):
    return -P * z + math.sin(t) + 0.3 * z[0] * z[1]


def _scipy_steps(t_end, max_step=math.inf):
    solver = RK45(_scipy_fun, 0.0, Z0, t_end, rtol=RTOL, atol=ATOL, max_step=max_step)
    times, dense = [0.0], []
    while solver.status == "running":
        solver.step()
        times.append(solver.t)
        dense.append(solver.dense_output())
    return np.array(times), dense, solver.nfev


def _steps(t_end, max_step=math.inf, max_steps=10**6):
    """All compiled steps of `_forced_decay` from (0, Z0) in one call, and the evaluations."""
    out = dormand_prince(
        _forced_decay, P, 0.0, Z0, np.empty(3), 0.0, t_end, RTOL, ATOL, max_step, max_steps
    )
    return out, out[-2]


def compiled_segment(compiled, t0, z0, t_end, triggers):
    """One segment of `compiled` on the compiled path, at the module's tolerances."""
    propagator = CompiledPropagator(lambda: compiled, rtol=RTOL, atol=ATOL)
    return propagator.propagate(t0, z0, t_end, triggers)


def test_the_tableau_is_scipys():
    """The Dormand-Prince coefficients frozen into the compiled stepper are scipy's RK45
    tableau (C, A, B, E, P), bit for bit."""
    for name in ("C", "A", "B", "E", "P"):
        copy, ref = getattr(engine_compiled, f"_{name}"), getattr(RK45, name)
        assert copy.shape == ref.shape and np.array_equal(copy, ref), name
    assert engine_compiled._STAGES == RK45.n_stages
    assert engine_compiled._EXPONENT == -1.0 / (RK45.error_estimator_order + 1)


@pytest.mark.parametrize("max_step", [math.inf, 0.05])
def test_dormand_prince_takes_scipys_steps(max_step):
    """Same steps as scipy's RK45 (count, boundaries to 1e-6 of a step), same right-hand-side
    count, and the same solution inside every step (to 1e-10, rtol being 1e-9)."""
    (ts, y_old, Q, _, _, _, _, status), nfev = _steps(5.0, max_step)
    ref_ts, ref_dense, ref_nfev = _scipy_steps(5.0, max_step)
    assert status == engine_compiled.OK
    assert ts.size == ref_ts.size and ts.size > 20
    assert np.all(np.abs(ts - ref_ts)[1:] <= 1e-6 * np.diff(ref_ts))
    assert nfev == ref_nfev
    dense = engine_compiled.DenseSteps(ts, ts[:-1], np.diff(ts), y_old, Q)
    probe = np.random.default_rng(3).uniform(0.0, 5.0, 200)
    reference = np.column_stack([ref_dense[np.searchsorted(ref_ts, t) - 1](t) for t in probe])
    np.testing.assert_allclose(dense(probe), reference, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(dense(probe[7]), reference[:, 7], rtol=1e-10, atol=1e-12)


def test_chunks_continue_one_pass_exactly(monkeypatch):
    """Steps taken 7 at a time from the returned state are the one-pass steps, bit for bit,
    and a segment cut into chunks of 1, 2, 4, .. steps crosses at the same instant."""
    (ts, y_old, Q, *_), _ = _steps(5.0)
    t, y, f, h_abs, parts = 0.0, Z0, np.empty(3), 0.0, []
    while t < 5.0:
        part = dormand_prince(_forced_decay, P, t, y, f, h_abs, 5.0, RTOL, ATOL, math.inf, 7)
        _, _, _, y, f, h_abs, _, _ = part
        t = part[0][-1]
        parts.append(part)
    assert np.array_equal(np.concatenate([ts[:1], *(p[0][1:] for p in parts)]), ts)
    assert np.array_equal(np.concatenate([p[1] for p in parts]), y_old)
    assert np.array_equal(np.concatenate([p[2] for p in parts]), Q)
    trig = Trigger("level", lambda t, z: 0.6 - z[0])
    compiled = CompiledDerivative(_forced_decay, P)
    whole = compiled_segment(compiled, 0.0, Z0, 5.0, [trig])
    monkeypatch.setattr(engine_compiled, "_FIRST_CHUNK", 1)
    chunked = compiled_segment(compiled, 0.0, Z0, 5.0, [trig])
    assert chunked.t1 == whole.t1 and chunked.which == whole.which == 0
    probe = np.linspace(0.0, whole.t1, 50)
    assert np.array_equal(chunked(probe), whole(probe))


def test_crossing_instant_agrees_with_the_scipy_path():
    """A state trigger's crossing on the compiled path against propagate_ode with scipy's
    RK45, to 1e-10 s; the segment ends there and evaluates to the crossing state."""
    trig = Trigger("level", lambda t, z: 0.6 - z[0])
    compiled = CompiledDerivative(_forced_decay, P)
    seg = compiled_segment(compiled, 0.0, Z0, 5.0, [trig])
    ref = propagate_ode(_scipy_fun, 0.0, Z0, 5.0, [trig], rtol=RTOL, atol=ATOL)
    assert seg.which == 0 and ref.which == 0
    assert seg.t1 == pytest.approx(ref.t1, abs=1e-10)
    assert seg(seg.t1)[0] == pytest.approx(0.6, abs=1e-10)


def test_an_excursion_inside_one_step_is_not_missed():
    """g > 0 only on a stretch of a tenth of a step, between the check points at 1/4 and 1/2
    of the step: every sample is negative, rule 1 flags the window, and the crossing is found
    at its exact instant (a sign test at the samples would miss it)."""
    ts = _steps(5.0)[0][0]
    k = ts.size // 2
    h = ts[k + 1] - ts[k]
    centre, half = ts[k] + 0.375 * h, 0.05 * h

    def g(t, z):
        return half**2 - (np.asarray(t) - centre) ** 2

    seg = compiled_segment(CompiledDerivative(_forced_decay, P), 0.0, Z0, 5.0, [Trigger("bump", g)])
    samples = g(ts[k] + h * np.array([0.0, 0.25, 0.5, 0.75, 1.0]), None)
    assert samples.max() < 0.0
    assert seg.which == 0 and seg.stats.maxima >= 1
    assert seg.t1 == pytest.approx(centre - half, abs=1e-12)


def test_a_non_finite_derivative_is_a_solver_error():
    """NaN from t = 0.5 on: the step size underflows there (as on the scipy path); NaN at the
    start is reported as such."""
    compiled = CompiledDerivative(_blows_up_after_half, np.zeros(1))
    with pytest.raises(SolverError, match="failed at t=0.5 s: required step size") as info:
        compiled_segment(compiled, 0.0, np.ones(2), 2.0, [])
    assert info.value.t == pytest.approx(0.5, abs=1e-9)
    with pytest.raises(SolverError, match="non-finite"):
        compiled_segment(compiled, 1.0, np.ones(2), 2.0, [])


def test_a_crossing_before_a_failure_ends_the_segment():
    """Steps past the crossing are discarded, a failure among them too."""
    trig = Trigger("late", lambda t, z: np.asarray(t) - 0.25)
    compiled = CompiledDerivative(_blows_up_after_half, np.zeros(1))
    seg = compiled_segment(compiled, 0.0, np.ones(2), 2.0, [trig])
    assert seg.which == 0 and seg.t1 == pytest.approx(0.25, abs=1e-14)
    np.testing.assert_allclose(seg(0.25), np.exp(-0.25), rtol=1e-9)


def _run(name, compiled, *overrides):
    return simulate(scenario(name, *overrides, f"solver.compiled={compiled}"))


def _six_agent(name, compiled):
    return _run(name, compiled, "output.dt=0.01")


@pytest.mark.parametrize(
    ("name", "overrides"),
    [("consensus_six_agents", ("output.dt=0.01",)), ("cpf_delay_coordination", ())],
)
def test_events_agree_with_scipys_rk45(name, overrides, monkeypatch):
    """§2.7 ETC-A (sine model) and the Mission A coordination model (constant v_d): compiled
    (the default) and scipy's RK45 give the same events, their times within 1e-9 s; the default
    really takes the compiled path, on every segment."""
    calls = []
    real = CompiledPropagator._propagate_impl
    monkeypatch.setattr(
        CompiledPropagator, "_propagate_impl", lambda *a: calls.append(1) or real(*a)
    )
    fast, slow = (_run(name, flag, *overrides) for flag in ("true", "false"))
    assert len(calls) == fast.summary["solver"]["segments"] > 400
    for mine, ref in zip(broadcasts(fast), broadcasts(slow), strict=True):
        assert mine.size == ref.size
        np.testing.assert_allclose(mine, ref, rtol=0, atol=1e-9)


def test_periodic_broadcasts_give_the_same_event_table():
    """Periodic broadcasts of the §2.7 network: the same event table on both paths."""
    fast, slow = (_six_agent("consensus_six_agents_periodic", flag) for flag in ("true", "false"))
    assert fast.events.equals(slow.events)


def test_etc_b_agrees_until_its_sequence_is_ill_conditioned():
    """ETC-B's event sequence is ill-conditioned: scipy's RK45 at rtol 1e-9 and at 1e-12 part
    after about 1 s. Before 0.9 s the compiled and scipy runs agree to 1e-9 s."""
    fast, slow = (_six_agent("consensus_six_agents_etc_b", flag) for flag in ("true", "false"))
    for mine, ref in zip(broadcasts(fast), broadcasts(slow), strict=True):
        mine, ref = mine[mine < 0.9], ref[ref < 0.9]
        assert mine.size == ref.size > 0
        np.testing.assert_allclose(mine, ref, rtol=0, atol=1e-9)
