"""Segment propagators on closed-form problems: the first event time is analytic."""

import math

import numpy as np
import pytest

from etcsim.engine import LtiDynamics, LtiPropagator, Trigger, propagate_ode

# x' = -x, x(0) = 1; the trigger (1 - x) - 0.5 >= 0 fires when x = 0.5, at t = ln 2.
DECAY = LtiDynamics(np.array([[-1.0]]), np.zeros(1))
HALF = Trigger("half", lambda t, z: (1.0 - z[0]) - 0.5)


def _located(seg):
    """Resolve the suspect windows of a lazy LTI segment as the agent does."""
    assert seg.needs_refine, "the LTI path first reports a suspect window"
    while seg.needs_refine:
        lo = seg.t1
        seg.refine()
        assert seg.t1 >= lo
    return seg


def test_lti_path_event_time_is_exact():
    seg = LtiPropagator(DECAY, scan_step=0.01).propagate(0.0, np.array([1.0]), 5.0, [HALF])
    seg = _located(seg)
    assert seg.which == 0
    assert abs(seg.t1 - math.log(2)) < 1e-13
    assert seg(0.3)[0] == pytest.approx(math.exp(-0.3), rel=1e-14)


def test_ode_path_event_time_within_tolerance():
    seg = propagate_ode(lambda t, z: -z, 0.0, np.array([1.0]), 5.0, [HALF], rtol=1e-10, atol=1e-12)
    assert seg.which == 0
    assert abs(seg.t1 - math.log(2)) < 1e-9


def test_time_dependent_threshold_crossing():
    """x' = 1 from 0 against h(t) = 1 - 0.5 t: x = h at t = 2/3."""
    ramp = LtiDynamics(np.zeros((1, 1)), np.ones(1))
    trig = Trigger("ramp", lambda t, z: z[0] - (1.0 - 0.5 * np.asarray(t)))
    seg = _located(LtiPropagator(ramp, scan_step=0.1).propagate(0.0, np.zeros(1), 3.0, [trig]))
    assert abs(seg.t1 - 2.0 / 3.0) < 1e-13


def test_defective_matrix_falls_back_to_expm():
    """A nilpotent Jordan block (double integrator) has no eigenbasis: x = t^2 / 2."""
    jordan = LtiDynamics(np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([0.0, 1.0]))
    prop = LtiPropagator(jordan, scan_step=0.05)
    trig = Trigger("reach", lambda t, z: z[0] - 2.0)
    seg = _located(prop.propagate(0.0, np.zeros(2), 5.0, [trig]))
    assert abs(seg.t1 - 2.0) < 1e-12
    np.testing.assert_allclose(seg(1.5), [1.125, 1.5], rtol=1e-13)


def test_no_crossing_runs_to_segment_end():
    seg = LtiPropagator(DECAY, scan_step=0.01).propagate(0.0, np.array([1.0]), 0.5, [HALF])
    assert seg.which is None and seg.t1 == 0.5


def test_two_triggers_in_one_bracket_take_the_earlier_root():
    early = Trigger("early", lambda t, z: (1.0 - z[0]) - 0.5)
    late = Trigger("late", lambda t, z: (1.0 - z[0]) - 0.5001)
    seg = LtiPropagator(DECAY, scan_step=0.5).propagate(0.0, np.array([1.0]), 5.0, [late, early])
    seg = _located(seg)
    assert seg.which == 1 and abs(seg.t1 - math.log(2)) < 1e-13
