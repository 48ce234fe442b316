"""One propagator contract (`etcsim.engine.integrate.Propagator`): every propagator on one
closed-form problem, the books it keeps, and the agent's choice of propagator."""

import math

import numpy as np
import pytest
from numba import njit

from etcsim.engine import ChannelSpec, LtiDynamics, SolverSpec, Topology, Trigger
from etcsim.engine.agent import propagator_for
from etcsim.engine.behaviour import CompiledDerivative
from etcsim.engine.compiled import RHS_SIGNATURE, CompiledPropagator
from etcsim.engine.integrate import (
    LtiPropagator,
    OdePropagator,
    SolverStats,
)
from tests.conftest import Ticker, run_behaviours

# x' = -x, x(0) = 1; the trigger (1 - x) - 0.5 >= 0 fires when x = 0.5, at t = ln 2.
DECAY = LtiDynamics(np.array([[-1.0]]), np.zeros(1))
HALF = Trigger("half", lambda t, z: (1.0 - z[0]) - 0.5)
RTOL, ATOL = 1e-10, 1e-12


@njit(RHS_SIGNATURE)
def _decay(t, z, p, dz):
    dz[0] = -z[0]


COMPILED_DECAY = CompiledDerivative(_decay, np.zeros(1))


def _minus(t, z):
    return -z


PROPAGATORS = {
    "lti": lambda: LtiPropagator(DECAY, scan_step=0.01),
    "scipy_rk45": lambda: OdePropagator(_minus, rtol=RTOL, atol=ATOL),
    "scipy_lsoda": lambda: OdePropagator(_minus, method="LSODA", rtol=RTOL, atol=ATOL),
    "compiled": lambda: CompiledPropagator(lambda: COMPILED_DECAY, rtol=RTOL, atol=ATOL),
}


def _to_the_end(seg):
    while seg.needs_refine:
        seg.refine()
    return seg


@pytest.mark.parametrize("kind", PROPAGATORS, ids=list(PROPAGATORS))
def test_every_propagator_locates_the_analytic_event(kind):
    """The first event at ln 2, to 1e-9 s (1e-13 s on the exact path), one segment counted,
    and the segment's solution is exp(-t)."""
    seg = _to_the_end(PROPAGATORS[kind]().propagate(0.0, np.ones(1), 5.0, [HALF]))
    assert seg.which == 0
    assert seg.t1 == pytest.approx(math.log(2), abs=1e-13 if kind == "lti" else 1e-9)
    assert seg.stats.segments == 1 and seg.stats.nfev > 0 and seg.stats.roots >= 1
    assert seg(0.3)[0] == pytest.approx(math.exp(-0.3), rel=1e-9)


@pytest.mark.parametrize("kind", PROPAGATORS, ids=list(PROPAGATORS))
def test_a_segment_of_no_length_is_constant_and_counted(kind):
    """t_stop <= t0: the state held, no solver run, one segment in the books."""
    seg = PROPAGATORS[kind]().propagate(1.0, np.array([0.7]), 1.0, [HALF])
    assert seg.t1 == 1.0 and seg.which is None
    assert seg.stats == SolverStats(segments=1)
    np.testing.assert_array_equal(seg(1.0), [0.7])


def test_a_refinement_returns_its_cost_and_adds_it_to_the_segment():
    """What `refine` spends on the lazy LTI path is in its return value and in the segment."""
    seg = LtiPropagator(DECAY, scan_step=0.01).propagate(0.0, np.ones(1), 5.0, [HALF])
    before = SolverStats(**seg.stats.as_dict())
    spent = SolverStats()
    while seg.needs_refine:
        spent += seg.refine()
    before += spent
    assert seg.stats == before and spent.roots == 1 and spent.nfev > 0


def test_solver_stats_add_field_by_field():
    total = SolverStats(1, 10, 2, 0)
    total += SolverStats(segments=2, nfev=5, maxima=3)
    assert total.as_dict() == {"segments": 3, "nfev": 15, "roots": 2, "maxima": 3}


class _Switching(Ticker):
    """A Ticker whose `lti()` is whatever the test sets, with a compiled right-hand side."""

    def __init__(self):
        super().__init__(0)
        self.current = None

    def lti(self):
        return self.current

    def compiled(self):
        return COMPILED_DECAY


@pytest.mark.parametrize(
    ("settings", "kind", "method"),
    [
        ({}, CompiledPropagator, None),
        ({"compiled": False}, OdePropagator, "RK45"),
        ({"method": "LSODA"}, OdePropagator, "LSODA"),
    ],
    ids=["compiled", "scipy_rk45", "lsoda"],
)
def test_the_nonlinear_propagator_is_chosen_once_from_the_settings(settings, kind, method):
    """Compiled RK45 where the behaviour has a compiled right-hand side and the settings allow
    it, else scipy's solver of ``solver.method``."""
    prop = propagator_for(_Switching(), SolverSpec(**settings))
    assert type(prop.nonlinear) is kind
    if method is not None:
        assert prop.nonlinear.method == method


def test_a_behaviour_without_a_compiled_rhs_is_stepped_by_scipy():
    prop = propagator_for(Ticker(0), SolverSpec())
    assert type(prop.nonlinear) is OdePropagator


def test_segments_follow_lti_and_keep_its_propagator_while_the_dynamics_are_the_same():
    """Behaviour rule 2: exact while `lti()` gives dynamics, nonlinear otherwise; a new
    dynamics object gets a new `LtiPropagator`, the same one keeps it."""
    b = _Switching()
    prop = propagator_for(b, SolverSpec(rtol=RTOL, atol=ATOL))
    b.current = DECAY
    first = _to_the_end(prop.propagate(0.0, np.ones(1), 5.0, [HALF]))
    exact = prop._exact
    _to_the_end(prop.propagate(0.0, np.ones(1), 5.0, [HALF]))
    assert prop._exact is exact
    b.current = None
    nonlinear = prop.propagate(0.0, np.ones(1), 5.0, [HALF])
    assert prop._exact is exact and nonlinear.scan is None
    b.current = LtiDynamics(DECAY.matrix.copy(), DECAY.offset.copy())
    _to_the_end(prop.propagate(0.0, np.ones(1), 5.0, [HALF]))
    assert prop._exact is not exact
    assert first.t1 == pytest.approx(nonlinear.t1, abs=1e-9)


def test_the_summary_counts_are_the_agents_stats_summed():
    """``summary.json``'s solver counters are the sum of every agent's `SolverStats`."""
    topology = Topology(np.array([[0.0, 1.0], [1.0, 0.0]]))
    behaviours = [Ticker(0, period=0.1, rate=1.0), Ticker(1, period=0.15)]
    sim = run_behaviours(behaviours, topology, ChannelSpec(), t_end=1.0)
    total = SolverStats()
    for agent in sim.agents.values():
        total += agent.stats
    assert total.segments > 2
    assert {k: sim.trace.counters[k] for k in total.as_dict()} == total.as_dict()
