"""The SLAP closed forms and vectorised paths agree with the plain formulas of spec 05.

Covered elsewhere: the CasADi and numpy g_d (tests/slap/test_tracker.py), the Schur-form ln det
and the OCP's objective against its numpy recursions (tests/slap/test_mpc.py), the closed-form
target against an adaptive integration of its field (tests/slap/test_slap.py). Here: the closed
form's velocity is the field at its position, and the tracker's output signals, computed on the
whole output grid at once, are the range (5.12) and bearing instant by instant, to 1e-12.
"""

import math

import numpy as np

from etcsim.estimation.ranges import slant_range
from etcsim.slap.agent import Pursuit, SlapTracker
from etcsim.slap.targets import DriftingTarget
from etcsim.slap.tracker import TrackerLimits


def test_the_closed_form_velocity_is_the_field_at_the_closed_form_position(rng):
    """q'(t) = u(q(t)) = [a + b cos(k x), a + b sin(k x)] from random starts and fields."""
    for _ in range(20):
        a, k = rng.uniform(0.1, 1.0), rng.uniform(0.01, 0.5)
        b = rng.uniform(-0.9, 0.9) * a
        target = DriftingTarget(tuple(rng.uniform(-200.0, 200.0, 2)), a, b, k)
        t = np.sort(rng.uniform(0.0, 2000.0, 50))
        x = target.position(t)[:, 0]
        field = np.column_stack([a + b * np.cos(k * x), a + b * np.sin(k * x)])
        np.testing.assert_allclose(target.velocity(t), field, rtol=0, atol=1e-12)


def test_tracker_signals_are_the_range_and_bearing_instant_by_instant(rng):
    """`SlapTracker.sample` on k instants equals slant_range (5.12) and atan2 per instant."""
    targets = (DriftingTarget((5.0, -5.0)), DriftingTarget((-40.0, 30.0), 0.3, -0.1, 0.05))
    depth = np.array([[-5.0, -12.0], [3.0, 0.0]])
    pursuit = Pursuit(2.0, 6, 0.5, 100.0, depth, targets)
    tracker = SlapTracker(1, [0.0, 0.0, 0.0, 1.0, 0.0], pursuit, TrackerLimits(), [rng, rng])
    t = np.sort(rng.uniform(0.0, 400.0, 30))
    z = rng.normal(0.0, 60.0, (5, t.size))
    columns = tracker.sample(t, z)[1]
    for k, tk in enumerate(t):
        for alpha, target in enumerate(targets):
            q = target.position(tk)
            plain = float(slant_range(z[:2, k], q, depth[1, alpha]))
            assert math.isclose(columns["distance"][k, alpha], plain, rel_tol=1e-12)
            bearing = math.atan2(z[1, k] - q[1], z[0, k] - q[0])
            assert math.isclose(columns["bearing"][k, alpha], bearing, rel_tol=0, abs_tol=1e-12)
