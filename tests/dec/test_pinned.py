"""The inlined closed loop that runs, `DecTracker.loop` and `derivative`, against the formulas.

The simulator integrates the plain-float fast path of `etcsim.dec.agent`; these tests pin it,
over random states, to the numpy functions it replaces (`position_error`, `kinematic_law`,
`rotation_2d`, `position_rate`, `attitude_step`, `correction_speed`, `extrapolate`,
`StCurve.desired`), 2-D and 3-D, Type I and II, saturated and not, to 1e-12.
"""

import numpy as np
import pytest
from scipy.linalg import expm

from etcsim.dec.agent import Coordination, DecTracker, TrackingLaw
from etcsim.dec.control import input_matrix, right_inverse
from etcsim.dec.dekf import DekfSettings
from etcsim.dec.kinematics import reorthonormalise
from etcsim.dec.st_curves import StCurve
from etcsim.estimation.gaussian import Estimate
from tests.dec.reference import (
    attitude_step,
    correction_speed,
    desired,
    extrapolate,
    kinematic_law,
    position_error,
    position_rate,
    rotation_2d,
    skew,
)

TOL = 1e-12
STATES = 200
OMEGA_BAR, K_C = 0.05, 0.2
NEIGHBOURS = (1, 2)
EPSILON = {2: [-0.5, 0.0], 3: [-0.5, 0.2, -0.1]}
BOUNDS = {  # spec 06 §1.1, as the mechanism uses them; "wide" never binds on these states
    2: {"tight": [[0.0, 2.0], [-0.4, 0.4]], "wide": [[-1e9, 1e9]] * 2},
    3: {"tight": [[0.0, 10.0], [-1.0, 1.0], [-1.0, 1.0], [-1.0, 1.0]], "wide": [[-1e9, 1e9]] * 4},
}


def _tracker(dim: int, law: str, bounds: str | None) -> DecTracker:
    """A tracker of `dim` with periodic coordination from two in-neighbours."""
    radii = (30.0, 25.0) if dim == 2 else (30.0, 25.0, 5.0)
    epsilon = np.array(EPSILON[dim])
    tracking = TrackingLaw(
        curve=StCurve(radii, phase=0.7, c=2.0),
        omega_bar=OMEGA_BAR,
        epsilon=epsilon,
        delta_bar=right_inverse(input_matrix(epsilon)),
        k_p=np.diag([0.4, 0.2, 0.3][:dim]) + 0.05,
        k_gamma=500.0,
        law=law,
        bounds=None if bounds is None else np.array(BOUNDS[dim][bounds]),
    )
    coordination = Coordination("periodic", K_C, 0.1, None, True, None)
    n = 2 * dim
    dekf = DekfSettings(2.0, np.eye(n), np.eye(n), 0.1, 0.5, 0.0, 0.5, 0.0)
    prior = Estimate(0.0, np.zeros(n), np.eye(n))
    attitude = 0.3 if dim == 2 else np.eye(3)
    pose = (np.zeros(dim), attitude)
    rng = np.random.default_rng(0)
    return DecTracker(
        0, tracking, coordination, dekf, NEIGHBOURS, True, pose, 0.0, prior, None, None, rng
    )


def _random_state(tracker: DecTracker, rng: np.random.Generator) -> tuple[float, np.ndarray]:
    """A time, a state z (3-D: a proper rotation), and random copies and v-hat set on the
    tracker, as its hooks would leave them."""
    d = tracker.dim
    attitude = [rng.uniform(-np.pi, np.pi)] if d == 2 else reorthonormalise(rng.normal(size=(3, 3)))
    p, q_hat = rng.normal(0.0, 40.0, d), rng.normal(0.0, 20.0, d)
    gamma, e_gamma = rng.uniform(-10.0, 10.0), rng.normal(0.0, 0.5)
    z = np.concatenate([p, np.ravel(attitude), [gamma, e_gamma], q_hat])
    k = len(NEIGHBOURS)
    tracker._value = gamma + rng.normal(0.0, 1.0, k)
    tracker._rate = OMEGA_BAR + rng.normal(0.0, 0.02, k)
    tracker._stamp = rng.uniform(0.0, 50.0, k)
    tracker._resum()
    tracker._v_hat = rng.normal(0.0, 0.5, d).tolist()
    return float(rng.uniform(50.0, 100.0)), z


def _reference(tracker: DecTracker, t: float, z: np.ndarray) -> dict[str, np.ndarray]:
    """The closed loop of spec 06 §3 from the numpy functions of `etcsim.dec`."""
    law, d = tracker.law, tracker.dim
    p, q_hat, v_hat = z[:d], z[tracker._q_hat], np.array(tracker._v_hat)
    gamma, e_gamma = z[tracker._gamma], z[tracker._e_gamma]
    rotation = rotation_2d(z[d]) if d == 2 else z[d : d + 9].reshape(3, 3)
    copies = extrapolate(tracker._value, tracker._rate, tracker._stamp, t)
    v_c = correction_speed(gamma, copies, K_C)
    omega_d = OMEGA_BAR + v_c
    r, tangent = law.curve.position(gamma), law.curve.tangent(gamma)
    e_p = position_error(rotation, p, r, q_hat, law.epsilon)
    np.testing.assert_allclose(
        e_p, rotation.T @ (p - desired(law.curve, gamma, q_hat)) - law.epsilon, rtol=TOL, atol=TOL
    )
    u = kinematic_law(law.delta_bar, rotation, tangent, omega_d, v_hat, e_p, law.k_p)
    raw = u
    if law.bounds is not None:
        u = np.clip(u, law.bounds[:, 0], law.bounds[:, 1])
    if law.law == "II":
        gamma_dot = omega_d + e_gamma
        e_gamma_dot = -law.k_gamma * e_gamma + e_p @ (rotation.T @ tangent)
    else:
        gamma_dot, e_gamma_dot = omega_d, 0.0
    turn = [u[1]] if d == 2 else (rotation @ skew(u[1:])).ravel()
    rate = np.concatenate([position_rate(rotation, u[0]), turn, [gamma_dot, e_gamma_dot], v_hat])
    return {
        "rows": rotation,
        "u": u,
        "v_c": v_c,
        "gamma_dot": gamma_dot,
        "e_gamma_dot": e_gamma_dot,
        "q_hat": q_hat,
        "v_hat": v_hat,
        "derivative": rate,
        "clipped": np.any(raw != u),
    }


CASES = [
    (d, law, bounds) for d in (2, 3) for law in ("I", "II") for bounds in (None, "wide", "tight")
]


@pytest.mark.parametrize(
    ("dim", "law", "bounds"), CASES, ids=[f"{d}d-type{law}-{b or 'free'}" for d, law, b in CASES]
)
def test_the_inlined_loop_and_derivative_are_the_formulas(dim, law, bounds):
    """Over random states the fast path's every output equals the numpy functions' to 1e-12;
    the tight bounds clip on some states, the wide ones on none."""
    tracker, rng = _tracker(dim, law, bounds), np.random.default_rng(dim * 10 + len(law))
    clipped = 0
    for _ in range(STATES):
        t, z = _random_state(tracker, rng)
        ref = _reference(tracker, t, z)
        rows, u, v_c, gamma_dot, e_gamma_dot, q_hat, v_hat = tracker.loop(t, z)
        got = {
            "rows": rows,
            "u": u,
            "v_c": v_c,
            "gamma_dot": gamma_dot,
            "e_gamma_dot": e_gamma_dot,
            "q_hat": q_hat,
            "v_hat": v_hat,
            "derivative": tracker.derivative(t, z),
        }
        for name, value in got.items():
            np.testing.assert_allclose(value, ref[name], rtol=TOL, atol=TOL, err_msg=name)
        clipped += ref["clipped"]
    assert (clipped > 0) == (bounds == "tight")


@pytest.mark.parametrize("law", ["I", "II"])
def test_the_3d_attitude_rate_generates_the_attitude_step(law, rng):
    """R' of `derivative` is R S(omega): `attitude_step` over h equals R expm(h R^T R') to 1e-12,
    so the integrated attitude and Rodrigues' step of `kinematics` describe one motion."""
    tracker = _tracker(3, law, None)
    for _ in range(50):
        t, z = _random_state(tracker, rng)
        _, u, *_ = tracker.loop(t, z)
        rotation = z[3:12].reshape(3, 3)
        generator = rotation.T @ tracker.derivative(t, z)[3:12].reshape(3, 3)
        for h in (1e-3, 0.1, 1.0):
            step = attitude_step(rotation, u[1:], h)
            np.testing.assert_allclose(step, rotation @ expm(h * generator), rtol=TOL, atol=TOL)
