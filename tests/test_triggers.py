"""Threshold functions and the state-error trigger, without simpy."""

import numpy as np
import pytest

from etcsim.triggers import ConstantThreshold, ExpDecayThreshold, state_error


def test_constant_threshold_is_flat_and_vectorised():
    h = ConstantThreshold(value=0.5)
    assert h(3.0) == 0.5
    np.testing.assert_array_equal(h(np.array([0.0, 1.0, 2.0])), [0.5, 0.5, 0.5])
    assert (h.lower, h.upper) == (0.5, 0.5)


def test_exp_decay_threshold_matches_c0_plus_c1_exp():
    """h(t) = c0 + c1 exp(-c2 t), spec 02 §4.3, with c_l = c0 and c_u = c0 + c1."""
    h = ExpDecayThreshold(c0=1e-3, c1=5.0, c2=1.0)
    t = np.array([0.0, 1.0, 10.0])
    np.testing.assert_allclose(h(t), 1e-3 + 5.0 * np.exp(-t), rtol=1e-15)
    assert h.lower == 1e-3 and h.upper == pytest.approx(5.001)


def test_exp_decay_without_decay_has_floor_c0_plus_c1():
    h = ExpDecayThreshold(c0=0.1, c1=0.4, c2=0.0)
    assert h.lower == pytest.approx(0.5) and h(7.0) == pytest.approx(0.5)


def test_state_error_is_norm_minus_threshold_per_column():
    x = np.array([[3.0, 0.0], [4.0, 1.0]])
    x_hat = np.zeros((2, 2))
    np.testing.assert_allclose(state_error(x, x_hat, np.array([1.0, 2.0])), [4.0, -1.0])
    assert state_error(np.array([1.0, 0.0]), np.zeros(2), 0.5) == pytest.approx(0.5)
