"""Batch least-squares localization (spec 04 §7.4, (4.12)) and RT-11."""

import numpy as np
import pytest

from etcsim.estimation import EXAMPLE1_TRACKER, EXAMPLE2_LAMBDA, Cycloid, slant_range
from etcsim.observability import batch_localize, lift, model_ranges

Q0, V = np.array([30.0, -40.0]), np.array([0.25, 0.3])
T = np.linspace(0.0, 200.0, 2001)  # RT-11: [0, 200] s, Ts = 0.1 s


def rt11_scene():
    """RT-11: Example-1 tracker, target q0 = (30, -40), v = (0.25, 0.3) truly constant."""
    p = EXAMPLE1_TRACKER.position(T)
    return p, slant_range(p, Q0 + T[:, None] * V)


def test_rt11_noise_free_recovers_the_lift():
    """RT-11: w_hat = f(x0) = (2500, -4.5, 0.1525, 30, -40, 0.25, 0.3) to 1e-6 relative."""
    p, r = rt11_scene()
    x0_hat, w_hat, info = batch_localize("const_velocity", T, p, r)
    np.testing.assert_allclose(w_hat, [2500, -4.5, 0.1525, 30, -40, 0.25, 0.3], rtol=1e-6)
    np.testing.assert_allclose(x0_hat, [*Q0, *V], rtol=1e-6)
    assert (info["rank"], info["n_cols"]) == (7, 7)


@pytest.mark.parametrize("seed", [0, 1])
def test_rt11_example1_noise(seed):
    """RT-11: with range noise std 0.5 m and tracker-position covariance diag(0.5, 0.5) m^2,
    the q0 error is below 1 m and the v error below 0.01 m/s (20-seed means about 0.15 m and
    1.3e-3 m/s)."""
    p, r = rt11_scene()
    rng = np.random.default_rng(seed)
    p_meas = p + rng.normal(0.0, np.sqrt(0.5), p.shape)
    r_meas = r + rng.normal(0.0, 0.5, r.shape)
    x0_hat, _, _ = batch_localize("const_velocity", T, p_meas, r_meas)
    assert np.linalg.norm(x0_hat[:2] - Q0) < 1.0
    assert np.linalg.norm(x0_hat[2:] - V) < 0.01


def test_a_constant_bias_in_y_moves_only_the_first_entry():
    """§7.4: adding sigma^2 to every r^2 (the bias E[n_r^2]) shifts w_hat_1 by sigma^2 and
    leaves position and velocity unchanged."""
    p, r = rt11_scene()
    _, w_hat, _ = batch_localize("const_velocity", T, p, np.sqrt(r**2 + 0.25))
    np.testing.assert_allclose(w_hat, [2500.25, -4.5, 0.1525, 30, -40, 0.25, 0.3], rtol=1e-6)


CIRCLE = Cycloid(rx=50.0, ry=50.0, omega=0.1)
MODELS = [
    ("fixed", CIRCLE, [20.0, 30.0], None),
    ("known_velocity", CIRCLE, [20.0, 30.0], [0.3, -0.1]),
    ("const_accel", EXAMPLE1_TRACKER, [30.0, -40.0, 0.25, 0.3, 1e-3, -2e-3], None),
    ("nav_current", EXAMPLE2_LAMBDA, [0.0, 0.0, 50.0, 0.2, 0.3, -0.1], None),
    ("nav_known_current", EXAMPLE2_LAMBDA, [0.0, 0.0, 50.0], [0.2, 0.3, -0.1]),
]


@pytest.mark.parametrize(
    ("model", "trajectory", "x0", "v_known"), MODELS, ids=[m[0] for m in MODELS]
)
def test_every_model_is_recovered_from_noise_free_ranges(model, trajectory, x0, v_known):
    """Noise-free ranges give x0 to 1e-6 relative for every model (lambda for navigation)."""
    path = trajectory.position(T)  # EXAMPLE2_LAMBDA is zero at t = 0
    r = model_ranges(model, T, path, x0, v_known=v_known)
    x0_hat, w_hat, _ = batch_localize(model, T, path, r, v_known=v_known)
    np.testing.assert_allclose(x0_hat, x0, rtol=1e-6, atol=1e-6 * np.max(np.abs(x0)))
    np.testing.assert_allclose(w_hat, lift(model, x0), rtol=1e-6, atol=1e-6 * np.max(np.abs(x0)))


def test_two_trackers_stack_their_rows():
    """Several trackers share w: a parked second tracker plus the RT-11 tracker recover x0."""
    p, r = rt11_scene()
    parked = np.tile([100.0, 0.0], (T.size, 1))
    r2 = slant_range(parked, Q0 + T[:, None] * V)
    x0_hat, _, info = batch_localize("const_velocity", T, [p, parked], [r, r2])
    np.testing.assert_allclose(x0_hat, [*Q0, *V], rtol=1e-6)
    assert info["rank"] == 7


def test_mismatched_inputs_name_the_argument():
    """Different numbers of paths and ranges, or ranges of the wrong length, are ValueErrors."""
    p, r = rt11_scene()
    with pytest.raises(ValueError, match="2 paths in `p_meas` but 1 in `r_meas`"):
        batch_localize("const_velocity", T, [p, p], [r])
    with pytest.raises(ValueError, match="`r_meas` must have shape"):
        batch_localize("const_velocity", T, p, r[:-1])
